# the Python module: see python/README.md
