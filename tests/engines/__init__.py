"""Independent field engines the tests check mrvalve's solvers against (not part of the package)."""
