"""OpenFOAM side of fricoll: environment, case writing, compiled-library cache, runs, results."""
