"""`blocks`: a flat floor with groups of same-size cubes stacked on each other, one colour per
group, after AirSim's Blocks world: strongly coloured, discriminative landmarks.

    from vpf_data.scenes import make_scene; make_scene("blocks", seed=0)

Groups are placed by seeded rejection sampling. They keep out of a corridor around the
registered reference paths of this scene (so those paths are clear by construction, with room
for the +-1 m jitter), and apart from each other.
"""

from __future__ import annotations

import colorsys

import numpy as np

from vpf_data.paths import reference_paths_for_scene
from vpf_data.scenes.base import Obstacle, Scene


class BlocksScene(Scene):
    name = "blocks"
    cube = 2.0  # cube edge, metres
    n_groups = 220
    corridor = 4.0  # metres kept free either side of each reference path

    def __init__(self, seed: int = 0):
        self.seed = seed
        self.bounds = (-110.0, 110.0, -110.0, 110.0)
        self.flight_bounds = (-95.0, 95.0, -95.0, 95.0)
        rng = np.random.default_rng(seed)
        corridors = [p.waypoints for p in reference_paths_for_scene(self.name)]
        self.groups = []  # (center_x, center_y, nx, ny, nz, rgba)
        self.obstacles = []
        tries = 0
        while len(self.groups) < self.n_groups and tries < 50_000:
            tries += 1
            nx, ny = rng.integers(1, 4, size=2)
            nz = int(rng.integers(1, 6))
            hx, hy = nx * self.cube / 2, ny * self.cube / 2
            # Half the groups are drawn near the paths, where the camera sees them best.
            xmin, xmax, ymin, ymax = self.bounds
            if corridors and rng.uniform() < 0.5:
                wp = corridors[int(rng.integers(len(corridors)))]
                i = int(rng.integers(len(wp) - 1))
                along = wp[i] + rng.uniform() * (wp[i + 1] - wp[i])
                c = along + rng.uniform(-18.0, 18.0, size=2)
                if not (xmin + hx <= c[0] <= xmax - hx and ymin + hy <= c[1] <= ymax - hy):
                    continue
            else:
                c = rng.uniform([xmin + hx, ymin + hy], [xmax - hx, ymax - hy])
            candidate = Obstacle(f"group{len(self.groups):03d}", "box", (float(c[0]), float(c[1])), (hx, hy), nz * self.cube)
            corners = np.array([c + [sx * hx, sy * hy] for sx in (-1, 0, 1) for sy in (-1, 0, 1)])
            if corridors and self.distance_to_polyline_keepout(corners, corridors).min() < self.corridor + min(hx, hy):
                continue
            if any(ob.distance(corners).min() < 2.0 for ob in self.obstacles):
                continue
            hue = rng.uniform()
            sat, val = rng.uniform(0.55, 1.0), rng.uniform(0.55, 1.0)
            rgb = colorsys.hsv_to_rgb(hue, sat, val)
            self.groups.append((c, int(nx), int(ny), nz, rgb))
            self.obstacles.append(candidate)

    def world_xml(self):
        xmin, xmax, ymin, ymax = self.bounds
        sx, sy = (xmax - xmin) / 2, (ymax - ymin) / 2
        assets = f"""    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.72 0.92" rgb2="0.92 0.95 1.0" width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.78 0.78 0.76" rgb2="0.72 0.72 0.70" mark="edge" markrgb="0.6 0.6 0.58" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="{sx / 4:.0f} {sy / 4:.0f}"/>"""
        # One box per group, textured with a world-aligned grid of cube edges: it looks like a
        # stack of cubes at a tenth of the geoms (llvmpipe's frame time grows with geom count).
        assets += """
    <texture name="cubes" type="2d" builtin="flat" rgb1="1 1 1" mark="edge" markrgb="0.35 0.35 0.35" width="64" height="64"/>"""
        # A plane's third size is MuJoCo's render grid spacing: small values tessellate the floor
        # into millions of quads and made each frame 3x slower on llvmpipe.
        bodies = [f'    <geom name="floor" type="plane" size="{sx:.1f} {sy:.1f} 10" material="floor"/>']
        for g, (c, nx, ny, nz, rgb) in enumerate(self.groups):
            assets += (f'\n    <material name="group{g:03d}" texture="cubes" texuniform="true" '
                       f'texrepeat="{1 / self.cube:g} {1 / self.cube:g}" rgba="{rgb[0]:.3f} {rgb[1]:.3f} {rgb[2]:.3f} 1"/>')
            hx, hy, hz = nx * self.cube / 2, ny * self.cube / 2, nz * self.cube / 2
            bodies.append(f'    <geom name="group{g:03d}" type="box" size="{hx:g} {hy:g} {hz:g}" '
                          f'pos="{c[0]:.3f} {c[1]:.3f} {hz:g}" material="group{g:03d}"/>')
        return assets, "\n".join(bodies), {}
