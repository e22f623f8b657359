"""fricoll: frictional-collisional granular suspension flows, theory and OpenFOAM cases."""

__version__ = "0.1.0"
