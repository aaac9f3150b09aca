"""Conventions every task shares: the CLI parser and exit codes, atomic outputs (HDF5 and
figure helpers follow)."""
