"""The exact JSON-ready form of an occupancy (no pickle): times as numbers, each set as hex WKB.

`OccupancySerialisation` holds `to_dict` and `from_dict`; `reach.Occupancy` inherits them.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import shapely

from .errors import OccupancyError

if TYPE_CHECKING:
    from .occupancy import Occupancy


class OccupancySerialisation:
    """`to_dict` / `from_dict` of `reach.Occupancy` (a base class of it)."""

    def to_dict(self) -> dict:
        """A JSON-ready dict, exact.

        WKB stores every coordinate as a binary double, so `from_dict(to_dict())` gives back the same
        geometries bit for bit (WKT text would round them).

        Returns
        -------
        dict
            {"times": [...] (s), "wkb": [hex WKB string of each set], "truncated_from": s or None}.
        """
        return {"times": self.times.tolist(), "wkb": [shapely.to_wkb(g, hex=True) for g in self.sets],
                "truncated_from": self.truncated_from}

    @classmethod
    def from_dict(cls, d: dict) -> Occupancy:
        """The inverse of `to_dict`.

        Also reads the older layout with WKT strings under "wkt" (coordinates as rounded when it was written);
        a dict without "truncated_from" is not truncated.

        Parameters
        ----------
        d : dict
            {"times": [...] (s), "wkb": [hex WKB strings]} or {"times": ..., "wkt": [WKT strings]}, optionally
            with "truncated_from" (s or None).

        Returns
        -------
        Occupancy
            The occupancy the dict describes.

        Raises
        ------
        OccupancyError
            Naming the problem, for a dict that is neither layout or holds a set that cannot be parsed (and for
            times or sets the `Occupancy` constructor rejects).
        """
        if not isinstance(d, dict) or "times" not in d or not ("wkb" in d or "wkt" in d):
            keys = sorted(d) if isinstance(d, dict) else type(d).__name__
            raise OccupancyError(f"an occupancy dict needs 'times' and 'wkb' (or the older 'wkt'), got {keys}")
        kind, parse = ("wkb", shapely.from_wkb) if "wkb" in d else ("wkt", shapely.from_wkt)
        texts = d[kind]
        if not isinstance(texts, (list, tuple)):
            raise OccupancyError(f"occupancy '{kind}' must be a list of strings, got {type(texts).__name__}")
        sets = []
        for i, text in enumerate(texts):
            try:
                sets.append(parse(text))
            except (shapely.errors.ShapelyError, TypeError, ValueError) as exc:
                raise OccupancyError(f"occupancy '{kind}'[{i}] is not a valid {kind.upper()} geometry "
                                     f"({str(text)[:40]!r}: {exc})") from None
        return cls(d["times"], sets, d.get("truncated_from"))
