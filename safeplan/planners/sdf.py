"""Signed distance fields of shapely sets sampled on small square grids, one grid per time slice.

Both planners look distances up in these grids instead of asking shapely for every sample: the NLP planner
passes the grid values as the coefficients of a CasADi B-spline, the spline planner interpolates them
bilinearly for thousands of candidates at once. The chosen plan is always checked exactly with shapely
afterwards (`safeplan.plan.check_trajectory`); the grids only have to be good enough to steer.

A stack holds K slices; slice k has its own square window: origin (K, 2) metres (the node (0, 0)),
spacing h (K,) metres and G x G nodes, node (i, j) at origin + (i h, j h). Values are metres, negative
inside a set, and `SDF_FAR` where no set is near.

Inside/outside is exact at the nodes (even-odd scanline over all rings, holes and parts included; a set
too small to hold a node marks its vertices' nearest nodes). Distances come from the exact Euclidean
distance transform of that mask (a feature transform, Felzenszwalb-Huttenlocher, Numba, all slices in
one call) with the boundary half a cell beyond the inside nodes: within half a cell of the truth. Static
obstacles (few edges, one slice) get exact point-to-edge distances at the nodes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

SDF_FAR = 5.0  # metres: the value where no set lies within a window (and the cap on all values)


_EDGE_CACHE: dict = {}  # id(geometry) -> (geometry, edges, vertices); the geometry is kept so its id stays unique


def geometry_edges(geom: BaseGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Edges (E, 4) = (x1, y1, x2, y2) of every ring of a polygonal geometry, and its vertices (V, 2), metres.

    Cached per geometry object (occupancies hand out the same objects again and again)."""
    hit = _EDGE_CACHE.get(id(geom))
    if hit is not None and hit[0] is geom:
        return hit[1], hit[2]
    out = _geometry_edges(geom)
    if len(_EDGE_CACHE) > 2048:
        _EDGE_CACHE.clear()
    _EDGE_CACHE[id(geom)] = (geom, *out)
    return out


def _geometry_edges(geom: BaseGeometry) -> tuple[np.ndarray, np.ndarray]:
    if geom is None or geom.is_empty:
        return np.zeros((0, 4)), np.zeros((0, 2))
    coords, ring = shapely.get_coordinates(shapely.get_rings(shapely.get_parts(geom)), return_index=True)
    follows = ring[1:] == ring[:-1]                    # point i and i + 1 belong to the same ring: an edge
    if not follows.any():
        return np.zeros((0, 4)), np.zeros((0, 2))
    edges = np.hstack([coords[:-1][follows], coords[1:][follows]])
    return edges, coords[:-1][follows]                 # every ring's points but its closing one


@numba.njit(cache=True)
def _rasterize_kernel(edges, edge_layer, verts, vert_layer, origins, spacing, size, mask):
    """Even-odd scanline fill of every layer's edges at the nodes, plus each vertex's nearest node (in place)."""
    n_layers = mask.shape[0]
    counts = np.zeros((n_layers, size, size + 1), dtype=np.int32)  # [layer, y index, first x index]
    for e in range(edges.shape[0]):
        k = edge_layer[e]
        ox, oy, h = origins[k, 0], origins[k, 1], spacing[k]
        x1, y1, x2, y2 = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        ja, jb = (y1 - oy) / h, (y2 - oy) / h
        lo = int(min(max(np.ceil(min(ja, jb)), 0.0), size))
        hi = int(min(max(np.ceil(max(ja, jb)), 0.0), size))
        for j in range(lo, hi):  # rows with min(y1, y2) <= Y < max(y1, y2)
            y_row = oy + j * h
            x_cross = x1 + (y_row - y1) / (y2 - y1) * (x2 - x1)
            col = int(min(max(np.ceil((x_cross - ox) / h), 0.0), size))
            counts[k, j, col] += 1
    for k in range(n_layers):
        for j in range(size):
            parity = 0
            for i in range(size):
                parity += counts[k, j, i]
                mask[k, i, j] = (parity % 2) == 1
    for v in range(verts.shape[0]):
        k = vert_layer[v]
        i = int(np.rint((verts[v, 0] - origins[k, 0]) / spacing[k]))
        j = int(np.rint((verts[v, 1] - origins[k, 1]) / spacing[k]))
        if 0 <= i < size and 0 <= j < size:
            mask[k, i, j] = True


def rasterize(layers, origins, spacing, size: int) -> np.ndarray:
    """Inside masks (K, size, size) for K layers: node (i, j) of layer k is in the set described by layers[k].

    `layers` is a list of K (edges (E, 4), vertices (V, 2)) pairs from `geometry_edges`; `origins` (K, 2)
    and `spacing` (K,) give each layer's window. Even-odd rule per row (exact at the nodes; a geometry must
    not overlap itself, which holds for valid shapely geometries), plus each vertex's nearest node.
    """
    n_layers = len(layers)
    origins = np.ascontiguousarray(origins, dtype=float).reshape(n_layers, 2)
    spacing = np.ascontiguousarray(spacing, dtype=float).reshape(n_layers)
    mask = np.zeros((n_layers, size, size), dtype=np.bool_)
    if n_layers == 0:
        return mask
    edges = np.ascontiguousarray(np.vstack([e for e, _ in layers] + [np.zeros((0, 4))]), dtype=float)
    verts = np.ascontiguousarray(np.vstack([v for _, v in layers] + [np.zeros((0, 2))]), dtype=float)
    edge_layer = np.repeat(np.arange(n_layers), [len(e) for e, _ in layers]).astype(np.int64)
    vert_layer = np.repeat(np.arange(n_layers), [len(v) for _, v in layers]).astype(np.int64)
    _rasterize_kernel(edges, edge_layer, verts, vert_layer, origins, spacing, size, mask)
    return mask


@numba.njit(cache=True)
def _nearest_seed(seed, fi, fj):
    """Feature transform: (fi, fj) = the seed node nearest to every node of a (G, G) grid (Euclidean, exact;
    a nearest-seed scan along the second axis, then Felzenszwalb-Huttenlocher's lower envelope along the first)."""
    g = seed.shape[0]
    big = 1e18
    col = np.empty((g, g), dtype=np.int64)   # nearest seed column within each row
    f = np.empty((g, g))                     # its squared distance
    for i in range(g):
        last = -1
        for j in range(g):
            if seed[i, j]:
                last = j
            col[i, j] = last
        nxt = -1
        for j in range(g - 1, -1, -1):
            if seed[i, j]:
                nxt = j
            best = col[i, j]
            if nxt >= 0 and (best < 0 or nxt - j < j - best):
                best = nxt
            col[i, j] = best
            f[i, j] = big if best < 0 else float((j - best) * (j - best))
    v = np.empty(g, dtype=np.int64)
    z = np.empty(g + 1)
    for j in range(g):
        k = 0
        v[0] = 0
        z[0] = -np.inf
        z[1] = np.inf
        for q in range(1, g):
            s = ((f[q, j] + q * q) - (f[v[k], j] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
            while s <= z[k]:
                k -= 1
                s = ((f[q, j] + q * q) - (f[v[k], j] + v[k] * v[k])) / (2.0 * q - 2.0 * v[k])
            k += 1
            v[k] = q
            z[k] = s
            z[k + 1] = np.inf
        k = 0
        for q in range(g):
            while z[k + 1] < q:
                k += 1
            fi[q, j] = v[k]
            fj[q, j] = col[v[k], j]


@numba.njit(cache=True)
def _signed_distance_kernel(mask, spacing, far, out):
    """Signed distances from the inner boundary (inside nodes with an outside 4-neighbour), taken to lie half a
    cell beyond those nodes: an outside node at D cells from its nearest boundary node gets (D - 1/2) h, an
    inside node -(D + 1/2) h. The nearest inside node of an outside node is always an inner boundary node, so
    outside values are the exact distance transform of the mask minus half a cell."""
    n_slices, g = mask.shape[0], mask.shape[1]
    seed = np.empty((g, g), dtype=np.bool_)
    fi = np.empty((g, g), dtype=np.int64)
    fj = np.empty((g, g), dtype=np.int64)
    for k in range(n_slices):
        any_seed = False
        n_in = 0
        for i in range(g):
            for j in range(g):
                inside = mask[k, i, j]
                n_in += inside
                edge = False
                if inside:
                    edge = ((i > 0 and not mask[k, i - 1, j]) or (i < g - 1 and not mask[k, i + 1, j])
                            or (j > 0 and not mask[k, i, j - 1]) or (j < g - 1 and not mask[k, i, j + 1]))
                seed[i, j] = edge
                any_seed = any_seed or edge
        if not any_seed:
            for i in range(g):
                for j in range(g):
                    out[k, i, j] = -far if n_in == g * g else far
            continue
        _nearest_seed(seed, fi, fj)
        h = spacing[k]
        for i in range(g):
            for j in range(g):
                d = np.hypot(i - fi[i, j], j - fj[i, j])
                val = -(d + 0.5) * h if mask[k, i, j] else (d - 0.5) * h
                out[k, i, j] = min(max(val, -far), far)


@numba.njit(cache=True)
def _rasterize_union_kernel(edges, layer_start, layer_slice, verts, vert_start, origins, spacing, size, mask):
    """Inside masks of the union of layers per slice (in place, mask (K, size, size) OR-ed): each layer is filled
    by the even-odd rule over its own edges edges[layer_start[l]:layer_start[l + 1]] in the window of its slice
    layer_slice[l]; a layer that holds no node marks its vertices' nearest nodes
    (verts[vert_start[l]:vert_start[l + 1]]) instead."""
    counts = np.zeros((size, size + 1), dtype=np.int32)  # [y index, first x index]
    for layer in range(layer_slice.shape[0]):
        k = layer_slice[layer]
        ox, oy, h = origins[k, 0], origins[k, 1], spacing[k]
        counts[:, :] = 0
        for e in range(layer_start[layer], layer_start[layer + 1]):
            x1, y1, x2, y2 = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
            ja, jb = (y1 - oy) / h, (y2 - oy) / h
            lo = int(min(max(np.ceil(min(ja, jb)), 0.0), size))
            hi = int(min(max(np.ceil(max(ja, jb)), 0.0), size))
            for j in range(lo, hi):  # rows with min(y1, y2) <= Y < max(y1, y2)
                y_row = oy + j * h
                x_cross = x1 + (y_row - y1) / (y2 - y1) * (x2 - x1)
                col = int(min(max(np.ceil((x_cross - ox) / h), 0.0), size))
                counts[j, col] += 1
        any_inside = False
        for j in range(size):
            parity = 0
            for i in range(size):
                parity += counts[j, i]
                if parity % 2 == 1:
                    mask[k, i, j] = True
                    any_inside = True
        if not any_inside:  # smaller than a cell: its vertices' nodes count as inside
            for v in range(vert_start[layer], vert_start[layer + 1]):
                i = int(np.rint((verts[v, 0] - ox) / h))
                j = int(np.rint((verts[v, 1] - oy) / h))
                if 0 <= i < size and 0 <= j < size:
                    mask[k, i, j] = True


def signed_distance_grids(layers, layer_slice, n_slices: int, origins, spacing, size: int) -> np.ndarray:
    """Signed distances (n_slices, size, size) in metres of the union of the layers of each slice.

    `layers` are (edges, vertices) pairs (`geometry_edges`), `layer_slice[l]` the slice of layer l; slice k's
    nodes are origins[k] + spacing[k] (i, j). Inside/outside is exact at the nodes (even-odd scanline per
    layer; a set too small to hold a node marks its vertices' nearest nodes instead). Distances: the exact
    Euclidean distance transform of the mask, with the boundary taken half a cell beyond the inside nodes;
    that is within half a cell of the truth (tests/test_planner_sdf.py). Slices with no set get SDF_FAR;
    values are capped at +-SDF_FAR.
    """
    origins = np.ascontiguousarray(origins, dtype=float).reshape(n_slices, 2)
    spacing = np.ascontiguousarray(spacing, dtype=float).reshape(n_slices)
    out = np.full((n_slices, size, size), SDF_FAR)
    if not layers:
        return out
    layer_slice = np.asarray(layer_slice, dtype=np.int64)
    edges = np.ascontiguousarray(np.vstack([e for e, _ in layers] + [np.zeros((0, 4))]), dtype=float)
    verts = np.ascontiguousarray(np.vstack([v for _, v in layers] + [np.zeros((0, 2))]), dtype=float)
    layer_start = np.concatenate([[0], np.cumsum([len(e) for e, _ in layers])]).astype(np.int64)
    vert_start = np.concatenate([[0], np.cumsum([len(v) for _, v in layers])]).astype(np.int64)
    mask = np.zeros((n_slices, size, size), dtype=np.bool_)
    _rasterize_union_kernel(edges, layer_start, layer_slice, verts, vert_start, origins, spacing, size, mask)
    _signed_distance_kernel(mask, spacing, SDF_FAR, out)
    return out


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


    def lookup_cubic(self, points) -> np.ndarray:
        """The uniform cubic B-spline whose coefficients are the grid values (what the NLP planner's rows use):
        points (..., K, 2) metres -> (..., K) metres. Coefficient (i, j) is centred at node (i, j); points are
        clamped to [1, G - 2] nodes, where the spline is defined."""
        pts = np.asarray(points, dtype=float)
        g = self.size
        u = np.clip((pts - self.origins) / self.spacing[:, None], 1.0, g - 2.0 - 1e-9)
        cell = np.floor(u).astype(int)
        f = u - cell

        def weights(t):
            return np.stack([(1 - t) ** 3 / 6, (3 * t ** 3 - 6 * t ** 2 + 4) / 6,
                             (-3 * t ** 3 + 3 * t ** 2 + 3 * t + 1) / 6, t ** 3 / 6], axis=-1)

        wx, wy = weights(f[..., 0]), weights(f[..., 1])
        k = np.broadcast_to(np.arange(len(self.spacing)), u.shape[:-1])
        out = np.zeros(u.shape[:-1])
        for a in range(4):
            for b in range(4):
                out += wx[..., a] * wy[..., b] * self.values[k, cell[..., 0] - 1 + a, cell[..., 1] - 1 + b]
        return out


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
    layers, layer_slice = [], []
    for k, geoms in enumerate(slice_sets):
        geoms = [g for g in geoms if g is not None and not g.is_empty]
        if not geoms:
            continue
        b = np.array([g.bounds for g in geoms])
        blo = np.maximum(lo[k], b[:, :2].min(axis=0) - pad)
        bhi = np.minimum(hi[k], b[:, 2:].max(axis=0) + pad)
        if np.any(bhi <= blo):
            continue  # every set is farther than pad from the reachable square
        win_c[k] = (blo + bhi) / 2
        win_h[k] = np.max(bhi - blo) / 2
        for g in geoms:
            layers.append(geometry_edges(g))
            layer_slice.append(k)
    origins, spacing = square_windows(win_c, win_h, size)
    values = signed_distance_grids(layers, layer_slice, n, origins, spacing, size)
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
        values = signed_distance_grids([(edges, verts)], [0], 1, origins, spacing, size)
    return SDFStack(origins, spacing, np.clip(values, -SDF_FAR, SDF_FAR))
