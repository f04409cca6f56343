"""State spaces, OMPL's decomposition, one module per space: the protocol (:mod:`.base`), R^n
(:mod:`.real`), SO(2) (:mod:`.so2`), SO(3) (:mod:`.so3`), products (:mod:`.compound`), SE(3) as its
own class (:mod:`.se3`) and the rigid bodies' spaces (:mod:`.rigid`). :mod:`oirrt3d.space` gives
them all under one name.
"""
