"""The named planning problems (TOML files), installed as ``snakeplan._problems``."""
