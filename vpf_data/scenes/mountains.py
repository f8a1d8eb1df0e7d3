"""`mountains`: an alpine valley after Unreal's "Landscape Mountains": gently rolling meadows,
clumps of pines and broad-leaved trees, boulders and frozen lakes, ringed by snowy mountains.

    from vpf_data.scenes import make_scene; make_scene("mountains", seed=0)

The terrain is one MuJoCo height field sampled from an analytic height function (Perlin fBm
for the meadows, ridged fBm for the mountains, flattened under the lakes). `ground_height`
interpolates the very samples MuJoCo gets, on MuJoCo's own triangulation, so the rendered
ground and the geometry queries agree exactly. The colour comes from one 2-D texture stretched
over the height field (MuJoCo maps a 2-D texture once across an hfield, image top = +y),
computed from height, slope and noise: grass low, rock on steep slopes, snow high, ice on lakes.

Trees and boulders are grouped into clumps, and each clump is one to three low-poly mesh geoms
(trunks, two crown tints; rocks) instead of geoms per tree: llvmpipe's frame time grows with the
number of geoms, and the same ~470 trees as 945 cylinder + ellipsoid geoms cost ~4x the CPU per
256x144 frame (60 vs 16 ms). Every tree and rock is still its own cylinder `Obstacle`.

Lakes, trees and rocks keep out of a corridor around the registered reference paths of this
scene (lakes may lie under a path: they are flat and low), and the meadow height is bounded so
those paths clear the ground by construction.
"""

from __future__ import annotations

import io
import math
import struct
from typing import NamedTuple

import numpy as np

from vpf_data.paths import reference_paths_for_scene
from vpf_data.scenes.base import Obstacle, Scene


def _smoothstep(e0, e1, x):
    t = np.clip((np.asarray(x, dtype=np.float64) - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


class _Perlin:
    """Seeded 2-D gradient noise, vectorised, roughly in [-1, 1]; fBm sums rotated octaves."""

    def __init__(self, rng: np.random.Generator, octaves: int = 8):
        p = rng.permutation(256)
        self.perm = np.concatenate([p, p])
        a = rng.uniform(0.0, 2.0 * math.pi, 256)
        self.gx, self.gy = np.cos(a), np.sin(a)
        # Each octave is rotated and shifted, so lattice directions do not line up across octaves.
        rot = rng.uniform(0.0, 2.0 * math.pi, octaves)
        self.rot = np.stack([np.cos(rot), np.sin(rot)], axis=1)
        self.shift = rng.uniform(0.0, 256.0, (octaves, 2))

    def noise(self, x, y):
        xf, yf = np.floor(x), np.floor(y)
        fx, fy = x - xf, y - yf
        xi, yi = xf.astype(np.int64) & 255, yf.astype(np.int64) & 255
        x1, y1 = (xi + 1) & 255, (yi + 1) & 255
        perm, gx, gy = self.perm, self.gx, self.gy

        def dot(ix, iy, dx, dy):
            h = perm[perm[ix] + iy]
            return gx[h] * dx + gy[h] * dy

        u = fx * fx * fx * (fx * (fx * 6 - 15) + 10)
        v = fy * fy * fy * (fy * (fy * 6 - 15) + 10)
        n0 = dot(xi, yi, fx, fy) + u * (dot(x1, yi, fx - 1, fy) - dot(xi, yi, fx, fy))
        n1 = dot(xi, y1, fx, fy - 1) + u * (dot(x1, y1, fx - 1, fy - 1) - dot(xi, y1, fx, fy - 1))
        return 1.414 * (n0 + v * (n1 - n0))

    def _octave(self, k, x, y, freq):
        c, s = self.rot[k]
        return self.noise(freq * (c * x - s * y) + self.shift[k, 0], freq * (s * x + c * y) + self.shift[k, 1])

    def fbm(self, x, y, scale: float, octaves: int, gain: float = 0.5):
        """Sum of `octaves` octaves, the first of wavelength `scale` metres, normalised to ~[-1, 1]."""
        total, amp, norm = 0.0, 1.0, 0.0
        for k in range(octaves):
            total = total + amp * self._octave(k, x, y, 2.0 ** k / scale)
            norm += amp
            amp *= gain
        return total / norm

    def ridged(self, x, y, scale: float, octaves: int):
        """Ridged multifractal in [0, 1]: sharp crests where the noise crosses zero; finer
        octaves are weighted by the coarser ones, so crests are rugged and valleys smooth."""
        total, amp, norm, weight = 0.0, 1.0, 0.0, 1.0
        for k in range(octaves):
            r = (1.0 - np.abs(self._octave(k, x, y, 2.0 ** k / scale))) ** 2
            total = total + amp * r * weight
            weight = np.clip(r * 1.6, 0.0, 1.0)
            norm += amp
            amp *= 0.5
        return total / norm


class _Mesh:
    """Accumulates outward-wound (counter-clockwise) triangle parts into one mesh."""

    def __init__(self):
        self.verts, self.faces, self.n = [], [], 0

    def add(self, v, f):
        self.verts.append(np.asarray(v, dtype=np.float64))
        self.faces.append(np.asarray(f, dtype=np.int64) + self.n)
        self.n += len(v)

    def ring_solid(self, rings, top=None, bottom=None, caps=True):
        """Rings of (n, 3) points, bottom to top, joined by quads; the ends are closed by the
        `top`/`bottom` points (cones, domes) or flat caps through the ring centres, or left
        open with caps=False (trunks: their ends are hidden in the ground and the crown)."""
        n = len(rings[0])
        v = list(np.concatenate(rings))
        f = []
        nxt = lambda i: (i + 1) % n  # noqa: E731
        for k in range(len(rings) - 1):
            b, t = k * n, (k + 1) * n
            for i in range(n):
                f += [(b + i, b + nxt(i), t + nxt(i)), (b + i, t + nxt(i), t + i)]
        if caps:
            last = (len(rings) - 1) * n
            v.append(top if top is not None else rings[-1].mean(axis=0))
            for i in range(n):
                f.append((last + i, last + nxt(i), len(v) - 1))
            v.append(bottom if bottom is not None else rings[0].mean(axis=0))
            for i in range(n):
                f.append((len(v) - 1, nxt(i), i))
        self.add(np.array(v), f)

    def xml(self, name: str, origin) -> str:
        v = np.concatenate(self.verts) - np.asarray(origin)
        f = np.concatenate(self.faces)
        vs = " ".join(f"{a:.3f}" for a in v.ravel())
        fs = " ".join(str(int(i)) for i in f.ravel())
        return f'    <mesh name="{name}" vertex="{vs}" face="{fs}"/>'


def _upsample(a: np.ndarray, f: int) -> np.ndarray:
    """Bilinear upsampling of an (m, m) or (m, m, c) array by an integer factor, texel centres
    aligned (Pillow's float images: ~10x faster than numpy here), as float32."""
    from PIL import Image

    a = np.asarray(a, dtype=np.float32)
    if a.ndim == 3:
        return np.stack([_upsample(a[..., k], f) for k in range(a.shape[2])], axis=2)
    size = (a.shape[1] * f, a.shape[0] * f)
    return np.asarray(Image.fromarray(a, mode="F").resize(size, Image.BILINEAR))


def _ring(cx, cy, z, r, n, phase, jitter=None):
    a = phase + np.arange(n) * (2.0 * math.pi / n)
    rr = r if jitter is None else r * jitter
    return np.stack([cx + rr * np.cos(a), cy + rr * np.sin(a), np.full(n, z)], axis=1)


class _Lake(NamedTuple):
    cx: float
    cy: float
    radius: float  # mean shore radius along the long axis, metres
    angle: float  # long axis direction
    aspect: float  # long over short axis
    harmonics: np.ndarray  # (k, 2): amplitude and phase of shore wobbles of order 2, 3, ...
    level: float  # ice surface height


class MountainsScene(Scene):
    name = "mountains"
    # Height-field samples per side: 520 m / 128 cells = 4.06 m cells. llvmpipe's frame time
    # grows with the hfield's triangle count (every cell is drawn, in view or not; splitting it
    # into tiles does not help): with 257 samples a 256x144 frame took ~35 ms of CPU against ~15
    # with 129. 4 m cells carry the meadows' swells and the lake banks.
    grid = 129
    tex_size = 2048  # terrain texture side: 0.25 m texels (smooth fields computed at 1 m, upsampled)
    corridor = 4.0  # metres kept free of trees and rocks either side of each reference path
    meadow_max = 1.1  # the flight area's rolling ground stays below this (paths fly at 2.5 m)
    n_lakes = 5
    n_clusters = 60
    n_rock_groups = 16

    # palette (linear-ish RGB in [0, 1])
    GRASS = np.array([0.33, 0.47, 0.18])
    GRASS_DRY = np.array([0.52, 0.55, 0.25])
    GRASS_DARK = np.array([0.22, 0.36, 0.14])
    FOREST = np.array([0.16, 0.26, 0.12])
    ROCK = np.array([0.46, 0.44, 0.41])
    ROCK_DARK = np.array([0.30, 0.29, 0.28])
    SNOW = np.array([0.94, 0.96, 0.99])
    ICE = np.array([0.78, 0.87, 0.94])
    ICE_DARK = np.array([0.55, 0.69, 0.82])
    HAZE = np.array([0.70, 0.78, 0.88])

    def __init__(self, seed: int = 0):
        self.seed = seed
        self.bounds = (-260.0, 260.0, -260.0, 260.0)
        self.flight_bounds = (-175.0, 175.0, -175.0, 175.0)
        rng = np.random.default_rng(seed)
        self._meadow_noise = _Perlin(rng)
        self._mountain_noise = _Perlin(rng)
        self._detail_noise = _Perlin(rng)
        self._corridors = [p.waypoints for p in reference_paths_for_scene(self.name)]
        if self._corridors:
            a = np.concatenate([wp[:-1] for wp in self._corridors])
            ab = np.concatenate([np.diff(wp, axis=0) for wp in self._corridors])
            self._segments = (a, ab, np.maximum((ab * ab).sum(axis=1), 1e-12))

        self.lakes = self._place_lakes(rng)
        xmin, xmax, ymin, ymax = self.bounds
        self._step = (xmax - xmin) / (self.grid - 1)
        xs = np.linspace(xmin, xmax, self.grid)
        gx, gy = np.meshgrid(xs, np.linspace(ymin, ymax, self.grid))
        # Row i is y = ymin + i * step (MuJoCo's hfield row 0 is -y), column j is x.
        self._heights = self._terrain(gx, gy)
        gy_, gx_ = np.gradient(self._heights, self._step)
        self._slopes = np.hypot(gx_, gy_)

        self.obstacles = []
        self.clusters = self._place_trees(rng)  # (kind, centre, trees [(x, y, z0, radius, height, shade)])
        self.rock_groups = self._place_rocks(rng)  # (centre, rocks [(x, y, z0, radius, height)])
        self._texture_png = self._texture(rng)

    # ------------------------------------------------------------ terrain
    def _meadow(self, x, y):
        """Rolling ground of the valley floor, in (0, meadow_max)."""
        n = self._meadow_noise.fbm(x, y, 70.0, 3) + 0.25 * self._meadow_noise.fbm(x, y, 14.0, 2)
        return self.meadow_max * (0.5 + 0.45 * np.tanh(1.5 * n))

    def _mountain_weight(self, x, y):
        """0 in the valley, rising to 1 at the world's edge; a rounded square (p = 6 norm) whose
        radius wobbles with low-frequency noise, so spurs reach in and valleys reach out."""
        rho = (np.abs(x) ** 6 + np.abs(y) ** 6) ** (1.0 / 6.0)
        rho = rho + 14.0 * self._mountain_noise.fbm(x, y, 160.0, 2)
        return _smoothstep(178.0, 255.0, rho)

    def _mountains(self, x, y):
        w = self._mountain_weight(x, y)
        # Five octaves: the finest (10 m) still spans two hfield cells; the texture adds the rest.
        ridges = self._mountain_noise.ridged(x, y, 160.0, 5)
        massif = 0.75 + 0.4 * self._mountain_noise.fbm(x + 500.0, y, 300.0, 2)  # taller in some directions
        return w ** 1.6 * (22.0 + 120.0 * massif * ridges ** 1.3)

    @staticmethod
    def _lake_shape(lake: _Lake, x, y):
        """Distance to the lake's centre over its (wobbly, elongated) shore radius: < 1 on the ice."""
        dx, dy = x - lake.cx, y - lake.cy
        c, s = math.cos(lake.angle), math.sin(lake.angle)
        u, v = c * dx + s * dy, (-s * dx + c * dy) * lake.aspect
        a = np.arctan2(v, u)
        wob = 1.0 + sum(amp * np.cos((k + 2) * a + ph) for k, (amp, ph) in enumerate(lake.harmonics))
        return np.hypot(u, v) / (lake.radius * wob)

    def _terrain(self, x, y):
        h = self._meadow(x, y) + self._mountains(x, y)
        for lake in self.lakes:
            d = self._lake_shape(lake, x, y)
            t = _smoothstep(1.0, 1.7, d)  # flat ice inside, a bank blending back to the meadow
            h = np.where(d < 1.9, lake.level * (1 - t) + h * t, h)
        return h

    def _interp(self, grid, x, y):
        """Piecewise-linear interpolation on MuJoCo's hfield triangles: each cell is split along
        its (x+, y+) diagonal (checked with mj_ray against single raised corners)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        n = self.grid - 1
        u = np.clip((x - self.bounds[0]) / self._step, 0.0, n - 1e-9)
        v = np.clip((y - self.bounds[2]) / self._step, 0.0, n - 1e-9)
        j, i = u.astype(np.int64), v.astype(np.int64)
        fu, fv = u - j, v - i
        h00, h10 = grid[i, j], grid[i, j + 1]
        h01, h11 = grid[i + 1, j], grid[i + 1, j + 1]
        return np.where(fu >= fv, h00 + fu * (h10 - h00) + fv * (h11 - h10),
                        h00 + fv * (h01 - h00) + fu * (h11 - h01))

    def ground_height(self, x, y):
        return self._interp(self._heights, x, y)

    def _path_distance(self, pts):
        """Distance from each point to the nearest reference path of this scene (all segments at
        once: placement asks this for thousands of single candidate points)."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        if not self._corridors:
            return np.full(len(pts), np.inf)
        a, ab, denom = self._segments
        t = np.clip(np.einsum("nsk,sk->ns", pts[:, None, :] - a, ab) / denom, 0.0, 1.0)
        return np.linalg.norm(pts[:, None, :] - (a + t[..., None] * ab), axis=2).min(axis=1)

    # ------------------------------------------------------------ placement
    def _place_lakes(self, rng):
        lakes = []
        for _ in range(5000):
            if len(lakes) == self.n_lakes:
                break
            r = rng.uniform(12.0, 24.0)
            c = rng.uniform([-150.0, -135.0], [150.0, 135.0])
            angle, aspect = rng.uniform(0.0, math.pi), rng.uniform(1.0, 1.7)
            harm = np.stack([rng.uniform(0.0, 0.2, 4) / np.arange(1, 5) ** 0.7, rng.uniform(0, 2 * math.pi, 4)], axis=1)
            # Within sight of a path: every other lake lies beside the paths, the rest may lie
            # under one (frozen and flat, they are flown over).
            dist = self._path_distance(c)[0]
            if dist > r + 40.0 or (len(lakes) % 2 == 1 and dist < r + 8.0):
                continue
            if any(math.hypot(c[0] - o.cx, c[1] - o.cy) < r + o.radius + 40.0 for o in lakes):
                continue
            # The ice lies a little below the lowest meadow around it, so it sits in a hollow.
            a = np.linspace(0, 2 * math.pi, 48, endpoint=False)
            disc = rng.uniform(-1, 1, (2, 200)) * r
            xs = np.concatenate([c[0] + 1.8 * r * np.cos(a), c[0] + disc[0]])
            ys = np.concatenate([c[1] + 1.8 * r * np.sin(a), c[1] + disc[1]])
            level = float(self._meadow(xs, ys).min()) - 0.15
            lakes.append(_Lake(float(c[0]), float(c[1]), float(r), float(angle), float(aspect), harm, level))
        return lakes

    def _site_ok(self, x, y, radius, placed):
        """Tree/rock site test: off the path corridors, lakes, steep or high ground, others."""
        if self._path_distance((x, y))[0] < self.corridor + radius:
            return False
        # (d is relative to the shore radius; across an elongated lake it is `aspect` times tighter)
        if any(self._lake_shape(lake, x, y) < 1.0 + lake.aspect * (radius + 2.0) / lake.radius for lake in self.lakes):
            return False
        if abs(x) > 235 or abs(y) > 235:
            return False
        if float(self.ground_height(x, y)) > 6.0 or float(self._interp(self._slopes, x, y)) > 0.35:
            return False
        return all(math.hypot(x - px, y - py) > 0.75 * (radius + pr) for px, py, pr in placed)

    def _place_trees(self, rng):
        clusters, placed = [], []  # placed: (x, y, radius) of every tree and rock so far
        fx0, fx1, fy0, fy1 = self.flight_bounds
        for _ in range(3000):
            if len(clusters) == self.n_clusters:
                break
            # Most clumps grow within sight of the paths; the rest anywhere up to the foothills.
            c = rng.uniform([fx0 - 25, fy0 - 25], [fx1 + 25, fy1 + 25])
            dist = self._path_distance(c)[0]
            if rng.uniform() < 0.7 and not (self.corridor + 4.0 < dist < 40.0):
                continue
            kind = "pine" if rng.uniform() < 0.65 else "broadleaf"
            n = int(rng.integers(1, 4)) if rng.uniform() < 0.2 else int(rng.integers(4, 15))
            spread = rng.uniform(3.0, 9.0)
            size = rng.uniform(0.8, 1.25)  # clump-wide size: old or young stand
            trees = []
            for _ in range(n * 6):
                if len(trees) == n:
                    break
                x, y = c + rng.normal(0.0, spread, 2)
                if kind == "pine":
                    height = size * rng.uniform(6.0, 12.0)
                    radius = height * rng.uniform(0.17, 0.23)
                else:
                    height = size * rng.uniform(5.0, 9.0)
                    radius = height * rng.uniform(0.26, 0.34)
                if not self._site_ok(x, y, radius, placed):
                    continue
                z0 = float(self.ground_height(x, y)) - 0.3  # sunk a little: no gap on slopes
                trees.append((float(x), float(y), z0, float(radius), float(height), int(rng.integers(2))))
                placed.append((x, y, radius))
            if not trees:
                continue
            for x, y, z0, radius, height, _ in trees:
                self.obstacles.append(Obstacle(f"tree{len(self.obstacles):03d}", "cylinder", (x, y), (radius,), z0 + height))
            clusters.append((kind, (float(c[0]), float(c[1])), trees))
        self._placed = placed
        return clusters

    def _place_rocks(self, rng):
        groups = []
        fx0, fx1, fy0, fy1 = self.flight_bounds
        for _ in range(2000):
            if len(groups) == self.n_rock_groups:
                break
            c = rng.uniform([fx0, fy0], [fx1, fy1])
            if not (self.corridor + 3.0 < self._path_distance(c)[0] < 35.0):
                continue
            rocks = []
            for _ in range(int(rng.integers(1, 5))):
                x, y = c + rng.normal(0.0, 2.5, 2)
                radius = rng.uniform(0.5, 2.2)
                if not self._site_ok(x, y, radius, self._placed):
                    continue
                height = radius * rng.uniform(0.6, 1.1)
                z0 = float(self.ground_height(x, y)) - 0.25 * height
                rocks.append((float(x), float(y), z0, float(radius), float(height)))
                self._placed.append((x, y, radius))
            if not rocks:
                continue
            for x, y, z0, radius, height in rocks:
                self.obstacles.append(Obstacle(f"rock{len(groups):02d}_{len(self.obstacles):03d}", "cylinder", (x, y), (radius,), z0 + height))
            groups.append(((float(c[0]), float(c[1])), rocks))
        return groups

    # ------------------------------------------------------------ texture
    def _texture(self, rng) -> bytes:
        from PIL import Image

        n, f = self.tex_size, 4  # fine texture side, coarse-to-fine factor
        xmin, xmax, ymin, ymax = self.bounds
        step = (xmax - xmin) / n

        def texel_centres(m):
            # Image row 0 is +y: MuJoCo puts a 2-D texture's top at the hfield's +y edge.
            xs = xmin + (np.arange(m) + 0.5) * (xmax - xmin) / m
            ys = ymax - (np.arange(m) + 0.5) * (ymax - ymin) / m
            return np.meshgrid(xs, ys)

        # Smooth fields (materials, snow line, patches) at 1 m, then upsampled: evaluating the
        # noise at every one of the 4 M texels would take ~20 s.
        x, y = texel_centres(n // f)
        h = self._interp(self._heights, x, y)
        slope = self._interp(self._slopes, x, y)
        dn = self._detail_noise
        mottle = dn.noise(x / 6.0, y / 6.0)
        patches = dn.fbm(x, y, 45.0, 3) + 0.35 * mottle  # meadow patches: lush, dry and dark grass
        col = self.GRASS + (self.GRASS_DRY - self.GRASS) * _smoothstep(0.1, 0.55, patches)[..., None]
        col = col + (self.GRASS_DARK - col) * _smoothstep(-0.15, -0.5, patches)[..., None]
        # Dark forest on the lower mountain flanks (painted, not modelled: it is always far away).
        forest = _smoothstep(0.0, 0.2, dn.fbm(x + 300, y, 35.0, 3) + 0.15 * mottle)
        forest = forest * _smoothstep(4.0, 8.0, h) * (1 - _smoothstep(24.0, 34.0, h + 5.0 * mottle)) * (1 - _smoothstep(0.8, 1.1, slope))
        col = col + (self.FOREST - col) * forest[..., None]
        # Rock where it is too steep for grass (less steep the higher up), in bands and blotches.
        steep = 1.0 - 0.45 * _smoothstep(10.0, 55.0, h)
        rock_t = _smoothstep(steep - 0.2, steep + 0.1, slope + 0.2 * mottle)
        rock_tone = _smoothstep(-0.4, 0.4, dn.noise(x / 10.0 + 77, y / 3.0) + 0.5 * mottle)
        rock = self.ROCK + (self.ROCK_DARK - self.ROCK) * rock_tone[..., None]
        col = col + (rock - col) * rock_t[..., None]
        # Snow above a ragged snow line, sliding off only the steepest faces.
        snowline = 36.0 + 10.0 * dn.fbm(x - 700, y, 70.0, 3)
        snow = _smoothstep(-3.0, 3.0, h - snowline + 6.0 * mottle) * (1 - _smoothstep(1.6, 2.2, slope + 0.4 * mottle))
        col = col + (self.SNOW - col) * snow[..., None]
        # Atmospheric perspective baked in: the mountains are always far from the drone.
        haze = 0.3 * _smoothstep(175.0, 260.0, np.maximum(np.abs(x), np.abs(y)))
        col = col + (self.HAZE - col) * haze[..., None]
        col = _upsample(col, f)

        # Fine grain at texel scale: seeded value noise (0.5 m and 2 m blobs) plus white noise.
        grain = (0.05 * _upsample(rng.standard_normal((n // 2, n // 2)), 2)
                 + 0.08 * _upsample(rng.standard_normal((n // 8, n // 8)), 8)
                 + 0.03 * rng.standard_normal((n, n), dtype=np.float32))
        col *= (1.0 + np.clip(grain, -0.25, 0.25))[..., None]

        def window(cx, cy, r):
            c0, c1 = max(int((cx - r - xmin) / step), 0), min(int((cx + r - xmin) / step) + 1, n)
            r0, r1 = max(int((ymax - cy - r) / step), 0), min(int((ymax - cy + r) / step) + 1, n)
            wx = xmin + (np.arange(c0, c1) + 0.5) * step
            wy = ymax - (np.arange(r0, r1) + 0.5) * step
            return (slice(r0, r1), slice(c0, c1)), *np.meshgrid(wx, wy)

        # Shade the ground under and around each tree and rock: contact shadows make them sit.
        for px, py, pr in self._placed:
            sub, wx, wy = window(px, py, 1.3 * pr)
            d2 = ((wx - px) ** 2 + (wy - py) ** 2) / (1.3 * pr) ** 2
            col[sub] *= (1.0 - 0.45 * np.clip(1.0 - d2, 0.0, 1.0))[..., None]
        # Frozen lakes: pale ice with darker clear patches and wind-polished streaks, a frosted
        # shore line and a thin band of snow drifted onto the bank.
        for lake in self.lakes:
            sub, lx, ly = window(lake.cx, lake.cy, 1.8 * lake.radius)
            d = self._lake_shape(lake, lx, ly)
            streak = dn.noise(lx / 10.0 + 0.3 * ly, ly / 1.6)
            clear = _smoothstep(0.0, 0.7, dn.fbm(lx + 900, ly, 14.0, 3) + 0.35 * streak)
            ice = self.ICE + (self.ICE_DARK - self.ICE) * clear[..., None]
            ice = ice + (self.SNOW - ice) * _smoothstep(0.96, 1.0, d)[..., None]
            on_ice = 1 - _smoothstep(1.0, 1.04, d)
            bank = _smoothstep(1.0, 1.02, d) * (1 - _smoothstep(1.03, 1.07 + 0.04 * streak, d))
            a = (on_ice + 0.7 * bank)[..., None]
            target = np.where((d < 1.02)[..., None], ice, self.SNOW)
            col[sub] = col[sub] * (1 - a) + target * a
        img = np.clip(col * 255.0 + 0.5, 0, 255).astype(np.uint8)
        buf = io.BytesIO()
        Image.fromarray(img).save(buf, format="PNG", compress_level=1)
        return buf.getvalue()

    # ------------------------------------------------------------ MuJoCo
    def _hfield_bytes(self) -> tuple[bytes, float, float]:
        """MuJoCo's binary hfield file: (int32 nrow, int32 ncol, float32 data), row 0 at -y. The
        compiler rescales elevations to [0, 1]; we do it ourselves so the size is exact."""
        lo, hi = float(self._heights.min()), float(self._heights.max())
        data = ((self._heights - lo) / (hi - lo)).astype(np.float32)
        return struct.pack("<ii", self.grid, self.grid) + data.tobytes(), lo, hi

    def world_xml(self):
        xmin, xmax, ymin, ymax = self.bounds
        sx, sy = (xmax - xmin) / 2, (ymax - ymin) / 2
        hbytes, lo, hi = self._hfield_bytes()
        files = {"mountains_terrain.bin": hbytes, "mountains_terrain.png": self._texture_png}
        assets = [
            '    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.36 0.56 0.86" rgb2="0.86 0.91 0.97" width="256" height="256"/>',
            '    <texture name="terrain" type="2d" file="mountains_terrain.png"/>',
            '    <material name="terrain" texture="terrain" specular="0" shininess="0"/>',
            f'    <hfield name="terrain" file="mountains_terrain.bin" size="{sx:g} {sy:g} {hi - lo:.4f} 1"/>',
        ]
        bodies = [f'    <geom name="terrain" type="hfield" hfield="terrain" pos="{(xmin + xmax) / 2:g} {(ymin + ymax) / 2:g} {lo:.4f}" material="terrain"/>']
        static = 'contype="0" conaffinity="0"'
        for k, (kind, c, trees) in enumerate(self.clusters):
            trunks = _Mesh()
            crowns = [_Mesh(), _Mesh()]
            for x, y, z0, radius, height, shade in trees:
                phase = (x * 7.3 + y * 3.1) % 6.283  # per-tree rotation of the low-poly rings
                if kind == "pine":
                    trunk_h, trunk_r = 0.18 * height + 0.3, 0.035 * height + 0.05
                    crown = crowns[shade]
                    # Three stacked cones, each narrower and higher: a spruce silhouette.
                    for t in range(3):
                        zb = z0 + trunk_h + t * 0.25 * (height - trunk_h)
                        rt = radius * (1.0 - 0.28 * t)
                        top = z0 + height if t == 2 else zb + 0.55 * (height - trunk_h)
                        crown.ring_solid([_ring(x, y, zb, rt, 7, phase + t)], top=np.array([x, y, top]))
                else:
                    trunk_h, trunk_r = 0.35 * height, 0.04 * height + 0.06
                    # Low-poly ellipsoid crown, radii jittered: a lumpy broad-leaved canopy.
                    zc, rz = z0 + trunk_h + 0.45 * (height - trunk_h), 0.55 * (height - trunk_h)
                    rings = []
                    for s in (-0.6, 0.05, 0.65):
                        jit = 1.0 + 0.13 * np.sin(np.arange(7) * 2.1 + x + s * 5)
                        rings.append(_ring(x, y, zc + rz * s, radius * math.sqrt(1 - s * s), 7, phase + s, jit))
                    crowns[shade].ring_solid(rings, top=np.array([x, y, zc + rz]), bottom=np.array([x, y, zc - rz]))
                trunks.ring_solid([_ring(x, y, z0, trunk_r, 5, phase), _ring(x, y, z0 + trunk_h + 0.5, trunk_r * 0.7, 5, phase)], caps=False)
            origin = (c[0], c[1], 0.0)
            pos = f'pos="{c[0]:.3f} {c[1]:.3f} 0"'
            assets.append(trunks.xml(f"trunks{k:02d}", origin))
            bodies.append(f'    <geom name="trunks{k:02d}" type="mesh" mesh="trunks{k:02d}" {pos} rgba="0.33 0.24 0.16 1" {static}/>')
            # Two crown tints per clump; pines dark blue-green, broad-leaved trees lighter.
            tints = ([(0.12, 0.27, 0.14), (0.17, 0.33, 0.16)] if kind == "pine"
                     else [(0.30, 0.45, 0.17), (0.40, 0.50, 0.19)])
            for s, mesh in enumerate(crowns):
                if mesh.n:
                    name = f"crowns{k:02d}_{s}"
                    r, g, b = tints[s]
                    assets.append(mesh.xml(name, origin))
                    bodies.append(f'    <geom name="{name}" type="mesh" mesh="{name}" {pos} rgba="{r} {g} {b} 1" {static}/>')
        for k, (c, rocks) in enumerate(self.rock_groups):
            mesh = _Mesh()
            for x, y, z0, radius, height in rocks:
                # A jittered UV sphere, flattened: a boulder.
                rings = []
                for s in (-0.7, -0.2, 0.3, 0.75):
                    jit = 1.0 + 0.18 * np.sin(np.arange(7) * 2.7 + x * 3 + s * 4)
                    rings.append(_ring(x, y, z0 + height * (0.5 + 0.5 * s), radius * math.sqrt(1 - s * s), 7, x + s, jit))
                mesh.ring_solid(rings, top=np.array([x + 0.1 * radius, y, z0 + height]), bottom=np.array([x, y, z0]))
            name = f"rocks{k:02d}"
            assets.append(mesh.xml(name, (c[0], c[1], 0.0)))
            grey = 0.42 + 0.08 * math.sin(k * 1.7)
            bodies.append(f'    <geom name="{name}" type="mesh" mesh="{name}" pos="{c[0]:.3f} {c[1]:.3f} 0" '
                          f'rgba="{grey:.3f} {grey * 0.97:.3f} {grey * 0.93:.3f} 1" {static}/>')
        return "\n".join(assets), "\n".join(bodies), files
