"""pih_drake: robust peg-in-hole insertion parameters learned in a Drake simulation."""

__version__ = "0.1.0"
