"""The snakeplan version, in one place.

It is read by the package, the files it writes (their ``snakeplan_version``), the caches it
keys and the build (pyproject's dynamic version).
"""

__version__ = "0.1.0"
