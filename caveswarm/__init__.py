"""caveswarm: teams of SphereX hopping robots exploring and mapping lava tubes and caves."""

__version__ = "0.1.0"
