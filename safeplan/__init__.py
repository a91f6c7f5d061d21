"""safeplan: a Dubins-car robot planning around people predicted by `reach`."""
from .errors import SafeplanError

__all__ = ["SafeplanError"]
