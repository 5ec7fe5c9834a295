"""The package's version string, its one owner: ``showroom.__version__`` and every module that
stamps a file (a GLB's generator, an asset folder's metadata) read it from here, so a low module
never imports the package's public API to learn it."""

__version__ = "0.1.0"
