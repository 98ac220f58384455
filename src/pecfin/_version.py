"""pecfin's version, in the base layer: the layers read it here, never from the package root
(which composes the layers and imports the app; docs/architecture.md)."""
__version__ = "0.1.0"
