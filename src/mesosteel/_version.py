"""The version of mesosteel (one place; the package and every writer read it here)."""
__version__ = "0.1.0"
