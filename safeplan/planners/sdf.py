"""Signed distance fields of shapely sets sampled on small square grids, one grid per time slice.

Both planners look distances up in these grids instead of asking shapely for every sample: the NLP planner
passes the grid values as the coefficients of a CasADi B-spline, the spline planner interpolates them
bilinearly for thousands of candidates at once. The chosen plan is always checked exactly with shapely
afterwards (`safeplan.plan.check_trajectory`); the grids only have to be good enough to steer.

A stack holds K slices; slice k has its own square window: origin (K, 2) metres (the node (0, 0)),
spacing h (K,) metres and G x G nodes, node (i, j) at origin + (i h, j h). Values are metres, negative
inside a set, and `SDF_FAR` where no set is near.

Rasterisation is exact at the nodes (even-odd scanline over all rings, holes and parts included); every
polygon vertex also marks its nearest node, so sets smaller than a cell still appear. Distances then come
from `scipy.ndimage.distance_transform_edt` (humans: many vertices, many slices) or exactly from the edges
(static obstacles: few edges, one slice).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy.ndimage import distance_transform_edt
from shapely.geometry.base import BaseGeometry

SDF_FAR = 5.0  # metres: the value where no set lies within a window (and the cap on all values)


def geometry_edges(geom: BaseGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Edges (E, 4) = (x1, y1, x2, y2) of every ring of a polygonal geometry, and its vertices (V, 2), metres."""
    if geom is None or geom.is_empty:
        return np.zeros((0, 4)), np.zeros((0, 2))
    rings = shapely.get_rings(shapely.get_parts(geom))
    edges, verts = [], []
    for ring in rings:
        c = shapely.get_coordinates(ring)
        if len(c) < 2:
            continue
        edges.append(np.hstack([c[:-1], c[1:]]))
        verts.append(c[:-1])
    if not edges:
        return np.zeros((0, 4)), np.zeros((0, 2))
    return np.vstack(edges), np.vstack(verts)


def rasterize(layers, origins, spacing, size: int) -> np.ndarray:
    """Inside masks (K, size, size) for K layers: node (i, j) of layer k is in the set described by layers[k].

    `layers` is a list of K (edges (E, 4), vertices (V, 2)) pairs from `geometry_edges`; `origins` (K, 2)
    and `spacing` (K,) give each layer's window. Even-odd rule per row (exact at the nodes; a geometry must
    not overlap itself, which holds for valid shapely geometries), plus each vertex's nearest node.
    """
    n_layers = len(layers)
    origins = np.asarray(origins, dtype=float).reshape(n_layers, 2)
    spacing = np.asarray(spacing, dtype=float).reshape(n_layers)
    counts = np.zeros((n_layers, size, size + 1), dtype=np.int32)
    mask = np.zeros((n_layers, size, size), dtype=bool)
    if n_layers == 0:
        return mask
    edge_layer = np.concatenate([np.full(len(e), k) for k, (e, _) in enumerate(layers)]).astype(int)
    if len(edge_layer):
        edges = np.vstack([e for e, _ in layers])
        ox, oy, h = origins[edge_layer, 0], origins[edge_layer, 1], spacing[edge_layer]
        # rows (node y index) each edge crosses: y1 <= Y < y2 or y2 <= Y < y1, Y = oy + j h
        ja = (edges[:, 1] - oy) / h
        jb = (edges[:, 3] - oy) / h
        lo = np.clip(np.ceil(np.minimum(ja, jb)), 0, size).astype(int)
        hi = np.clip(np.ceil(np.maximum(ja, jb)), 0, size).astype(int)  # rows lo..hi-1 are crossed
        n_rows = hi - lo
        keep = n_rows > 0
        if np.any(keep):
            e_idx = np.repeat(np.nonzero(keep)[0], n_rows[keep])
            starts = np.repeat(lo[keep], n_rows[keep])
            offsets = np.arange(len(e_idx)) - np.repeat(np.cumsum(n_rows[keep]) - n_rows[keep], n_rows[keep])
            rows = starts + offsets
            e = edges[e_idx]
            y_row = oy[e_idx] + rows * h[e_idx]
            frac = (y_row - e[:, 1]) / (e[:, 3] - e[:, 1])
            x_cross = e[:, 0] + frac * (e[:, 2] - e[:, 0])
            first_col = np.clip(np.ceil((x_cross - ox[e_idx]) / h[e_idx]), 0, size).astype(int)
            np.add.at(counts, (edge_layer[e_idx], rows, first_col), 1)
        mask = (np.cumsum(counts, axis=2)[:, :, :size] % 2) == 1
    for k, (_, verts) in enumerate(layers):
        if len(verts):
            ij = np.rint((verts - origins[k]) / spacing[k]).astype(int)
            ok = np.all((ij >= 0) & (ij < size), axis=1)
            mask[k, ij[ok, 1], ij[ok, 0]] = True  # [layer, y, x] until the swap below
    # counts were indexed (row = y index, column = x index); masks are indexed [x, y]
    return np.ascontiguousarray(np.swapaxes(mask, 1, 2))


def signed_distance_from_masks(mask, spacing) -> np.ndarray:
    """Signed distances (K, G, G) in metres from inside masks (K, G, G) on grids of spacing (K,) metres.

    Outside nodes get (distance to the nearest inside node - h/2), inside nodes minus (distance to the
    nearest outside node - h/2): the boundary is taken half a cell from the nodes. Empty slices get
    SDF_FAR; values are capped at +-SDF_FAR.
    """
    mask = np.asarray(mask, dtype=bool)
    k, g, _ = mask.shape
    spacing = np.asarray(spacing, dtype=float).reshape(k, 1, 1)
    # one EDT call for all slices: a huge spacing between slices keeps every slice on its own
    sampling = (4.0 * g, 1.0, 1.0)
    out_cells = distance_transform_edt(~mask, sampling=sampling)
    in_cells = distance_transform_edt(mask, sampling=sampling)
    sdf = np.where(mask, -(in_cells - 0.5), out_cells - 0.5) * spacing
    empty = ~mask.any(axis=(1, 2))
    sdf[empty] = SDF_FAR
    full = mask.all(axis=(1, 2))
    sdf[full] = -SDF_FAR
    return np.clip(sdf, -SDF_FAR, SDF_FAR)


def exact_distance_to_edges(points, edges, chunk: int = 4096) -> np.ndarray:
    """Euclidean distance (M,) from each point (M, 2) to the nearest of the segments `edges` (E, 4), metres."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(edges) == 0:
        return np.full(len(pts), np.inf)
    a = edges[None, :, :2]
    ab = (edges[:, 2:] - edges[:, :2])[None]
    ab2 = np.maximum(np.sum(ab * ab, axis=-1), 1e-300)
    out = np.empty(len(pts))
    for s in range(0, len(pts), chunk):
        p = pts[s:s + chunk, None, :]
        u = np.clip(np.sum((p - a) * ab, axis=-1) / ab2, 0.0, 1.0)
        d = p - a - u[..., None] * ab
        out[s:s + chunk] = np.sqrt(np.min(np.sum(d * d, axis=-1), axis=1))
    return out


@dataclass
class SDFStack:
    """K signed distance grids (values (K, G, G) metres) with windows origin (K, 2) and spacing h (K,)."""

    origins: np.ndarray
    spacing: np.ndarray
    values: np.ndarray

    @property
    def size(self) -> int:
        return self.values.shape[1]

    def lookup(self, points) -> np.ndarray:
        """Bilinear interpolation: points (..., K, 2) metres -> signed distances (..., K) metres.

        Points outside a slice's window are clamped onto it (the windows are chosen so that only far
        points leave them).
        """
        pts = np.asarray(points, dtype=float)
        g = self.size
        u = (pts - self.origins) / self.spacing[:, None]
        u = np.clip(u, 0.0, g - 1 - 1e-9)
        i = u.astype(int)
        f = u - i
        k = np.broadcast_to(np.arange(len(self.spacing)), u.shape[:-1])
        v = self.values
        i0, j0 = i[..., 0], i[..., 1]
        fx, fy = f[..., 0], f[..., 1]
        return ((1 - fx) * (1 - fy) * v[k, i0, j0] + fx * (1 - fy) * v[k, i0 + 1, j0]
                + (1 - fx) * fy * v[k, i0, j0 + 1] + fx * fy * v[k, i0 + 1, j0 + 1])


def square_windows(centers, half_widths, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Origins (K, 2) and spacings (K,) of square windows of `size` nodes centred at `centers` (K, 2)."""
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    half = np.maximum(np.asarray(half_widths, dtype=float).reshape(-1), 1e-3)
    spacing = 2 * half / (size - 1)
    return centers - half[:, None], spacing


def human_sdf_stack(slice_sets, reach_centers, reach_half_widths, pad: float, size: int) -> SDFStack:
    """SDF grids of the union of the sets of each slice.

    `slice_sets[k]` is a list of shapely geometries (one per human) at slice k. Slice k's window is the
    robot's reachable square (centre `reach_centers[k]`, half width `reach_half_widths[k]`) cut down to
    the sets' bounding box grown by `pad` metres, so near-term slices and small sets get fine cells.
    Nodes farther than `pad` from every set may be left out of a window: a lookup there clamps onto the
    window, whose border lies at least `pad` from the sets.
    """
    n = len(slice_sets)
    centers = np.asarray(reach_centers, dtype=float).reshape(n, 2)
    reach_half = np.asarray(reach_half_widths, dtype=float).reshape(n)
    lo = centers - reach_half[:, None]
    hi = centers + reach_half[:, None]
    win_c = centers.copy()
    win_h = reach_half.copy()
    layers, layer_slice, active = [], [], np.zeros(n, dtype=bool)
    for k, geoms in enumerate(slice_sets):
        geoms = [g for g in geoms if g is not None and not g.is_empty]
        if not geoms:
            continue
        b = np.array([g.bounds for g in geoms])
        blo = np.maximum(lo[k], b[:, :2].min(axis=0) - pad)
        bhi = np.minimum(hi[k], b[:, 2:].max(axis=0) + pad)
        if np.any(bhi <= blo):
            continue  # every set is farther than pad from the reachable square
        active[k] = True
        win_c[k] = (blo + bhi) / 2
        win_h[k] = np.max(bhi - blo) / 2
        for g in geoms:
            layers.append(geometry_edges(g))
            layer_slice.append(k)
    origins, spacing = square_windows(win_c, win_h, size)
    values = np.full((n, size, size), SDF_FAR)
    if layers:
        layer_slice = np.asarray(layer_slice)
        masks = rasterize(layers, origins[layer_slice], spacing[layer_slice], size)
        merged = np.zeros((n, size, size), dtype=bool)
        np.logical_or.at(merged, layer_slice, masks)
        idx = np.nonzero(active)[0]
        values[idx] = signed_distance_from_masks(merged[idx], spacing[idx])
    return SDFStack(origins, spacing, values)


def obstacle_sdf(geom: BaseGeometry, center, half_width: float, size: int,
                 exact_budget: float = 3e6) -> SDFStack:
    """One SDF grid (a stack of K = 1) of a static geometry over a square window around `center`.

    Distances are exact at the nodes (point-to-edge) when nodes x edges <= `exact_budget`, else from the
    raster's distance transform.
    """
    origins, spacing = square_windows(np.asarray(center, dtype=float)[None], [half_width], size)
    if geom is None or geom.is_empty:
        return SDFStack(origins, spacing, np.full((1, size, size), SDF_FAR))
    edges, verts = geometry_edges(geom)
    b = np.asarray(geom.bounds)
    lo, hi = origins[0], origins[0] + spacing[0] * (size - 1)
    if np.any(b[2:] < lo - SDF_FAR) or np.any(b[:2] > hi + SDF_FAR):
        return SDFStack(origins, spacing, np.full((1, size, size), SDF_FAR))
    mask = rasterize([(edges, np.zeros((0, 2)))], origins, spacing, size)
    if size * size * len(edges) <= exact_budget:
        ax = origins[0, 0] + spacing[0] * np.arange(size)
        ay = origins[0, 1] + spacing[0] * np.arange(size)
        gx, gy = np.meshgrid(ax, ay, indexing="ij")
        d = exact_distance_to_edges(np.column_stack([gx.ravel(), gy.ravel()]), edges).reshape(size, size)
        values = np.where(mask[0], -d, d)[None]
    else:
        mask |= rasterize([(edges, verts)], origins, spacing, size)
        values = signed_distance_from_masks(mask, spacing)
    return SDFStack(origins, spacing, np.clip(values, -SDF_FAR, SDF_FAR))
