"""The package version: a leaf that any module may import (the package root imports the
planners, so a module below them that imported ``oirrt3d.__version__`` would close a cycle).
"""

__version__ = "0.3.0"
