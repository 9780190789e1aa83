"""Structure characterisation (thesis chapters 4, 5, appendix A.1), freud-like.

Every method is configured once, `compute(structure)` returns the method object, results are
read-only properties and `report()` gives the JSON-able dict stored under the method's key in
report.json. Contact-based methods accept a shared contact list, `compute(s, contacts=c)` with
`c = neighbors.contacts(s, tolerance, diameter)`, so a suite searches contacts once.
Lengths are in particle diameters d0 where the thesis uses them (r/d0), angles in degrees.

    >>> from warpgel.analysis import Coordination, StraightPaths
    >>> Coordination(tolerance=0.01).compute(structure).mean
    >>> StraightPaths(theta_c=30, l_max=20).compute(structure).report()

Importing this package compiles no kernels; Warp work starts inside compute().
"""

from .angles import BondAngles, DihedralAngles
from .clusters import Clusters
from .common_neighbors import CommonNeighbors
from .coordination import Coordination
from .density import DensityFluctuation
from .neighbors import Pairs, contacts, find_pairs
from .pores import PoreSizes
from .rdf import RDF
from .straight_paths import StraightPaths
from .tracking import ParticleTracker
from .voronoi import Voronoi

__all__ = [
    "RDF",
    "BondAngles",
    "Clusters",
    "CommonNeighbors",
    "Coordination",
    "DensityFluctuation",
    "DihedralAngles",
    "Pairs",
    "ParticleTracker",
    "PoreSizes",
    "StraightPaths",
    "Voronoi",
    "contacts",
    "find_pairs",
]
