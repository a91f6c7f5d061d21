"""The configuration layer shared by scenario and sweep files: TOML tables with typed keys (`tables`) and
dotted keys into nested tables (`keys`)."""
from ..errors import ConfigError
from .keys import get_key, parse_key, render_key, set_key
from .tables import (REQUIRED, Table, convert, describe, did_you_mean, is_number, nonneg, positive, read_text,
                     read_toml)

__all__ = ["ConfigError", "REQUIRED", "Table", "convert", "describe", "did_you_mean", "is_number", "nonneg",
           "positive", "read_text", "read_toml", "get_key", "parse_key", "render_key", "set_key"]
