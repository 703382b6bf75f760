"""The package version (one place; pyproject reads it, the root re-exports it)."""

__all__ = ["__version__"]

__version__ = "0.2.0"
