"""The search tree's bookkeeping against brute force: costs after rewiring, children, pruning."""

import numpy as np
import pytest

from oirrt3d.planners.tree import Tree
from oirrt3d.space import ConfigurationSpace


def recomputed_costs(tree: Tree) -> np.ndarray:
    """Cost-to-come of every node by walking to the root along parents."""
    out = np.zeros(len(tree))
    for i in range(1, len(tree)):
        j, c = i, 0.0
        while j > 0:
            p = int(tree.parent[j])
            c += tree.space.distance(tree.points[p], tree.points[j])
            j = p
        out[i] = c
    return out


def random_tree(rng, size: int) -> Tree:
    space = ConfigurationSpace([0, 0, 0], [1, 1, 1], [1.0, 2.0, 0.5])
    tree = Tree(space, np.full(3, 0.5), capacity=4)  # small capacity: growth is exercised too
    for _ in range(size - 1):
        q = rng.random(3)
        p = int(rng.integers(len(tree)))
        tree.add(q, p, float(tree.cost[p] + space.distance(tree.points[p], q)))
    return tree


@pytest.mark.parametrize("seed", range(5))
def test_rewiring_keeps_costs_children_and_parents_consistent(seed):
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, 300)
    for _ in range(400):
        i = int(rng.integers(1, len(tree)))
        p = int(rng.integers(len(tree)))
        ancestors, j = set(), p
        while j >= 0:
            ancestors.add(j)
            j = int(tree.parent[j])
        if i in ancestors:
            continue  # would make a cycle; the planner never does this
        tree.rewire(i, p, float(tree.cost[p] + tree.space.distance(tree.points[p], tree.points[i])))
    assert np.allclose(tree.cost, recomputed_costs(tree))
    for i in range(len(tree)):
        assert sorted(tree.children(i)) == sorted(np.flatnonzero(tree.parent == i).tolist())


@pytest.mark.parametrize("seed", range(5))
def test_prune_keeps_every_ancestor_of_a_kept_node_and_renumbers_consistently(seed):
    rng = np.random.default_rng(seed)
    tree = random_tree(rng, 400)
    points, parent = tree.points.copy(), tree.parent.copy()
    keep = rng.random(len(tree)) < 0.1
    must = keep.copy()
    for i in np.flatnonzero(keep):
        j = i
        while j >= 0:
            must[j] = True
            j = parent[j]
    must[0] = True
    remap = tree.prune(keep)
    assert np.array_equal(remap >= 0, must)
    kept = np.flatnonzero(must)
    assert np.array_equal(remap[kept], np.arange(len(kept)))  # order kept, root first
    assert np.array_equal(tree.points, points[kept])
    assert tree.parent[0] == -1 and np.array_equal(tree.parent[1:], remap[parent[kept[1:]]])
    assert np.allclose(tree.cost, recomputed_costs(tree))
    for i in range(len(tree)):
        assert sorted(tree.children(i)) == sorted(np.flatnonzero(tree.parent == i).tolist())
    idx, _ = tree.nn.nearest(points[kept[-1]], 1)
    assert idx[0] == len(kept) - 1
    assert tree.generation == 1


def test_memory_per_node_is_a_few_dozen_bytes():
    rng = np.random.default_rng(0)
    space = ConfigurationSpace([0, 0, 0], [1, 1, 1])
    tree = Tree(space, np.zeros(3), capacity=1 << 15)
    for q in rng.random(((1 << 15) - 1, 3)):
        tree.add(q, 0, 0.0)
    assert tree.nbytes() / len(tree) < 200
