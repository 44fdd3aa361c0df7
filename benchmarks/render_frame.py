"""Time one rendered frame (3D view and cross-section, 640 pixels wide) of a quick
sample and of a paper-scale one, on the Taichi backend chosen (default CPU).

    python benchmarks/render_frame.py [--arch cpu|cuda] [--repeat 5]

The paper-scale sample is 168,676 soil spheres (d 0.6-1.8 cm) at random in the
paper's 60 x 60 x 80 cm box (the count and sizes matter for the renderer, not
whether they overlap); the quick one is the srm-quick sample from the cache (or,
absent, 1,761 random spheres in its box). Prints one JSON line per scene.
"""
import argparse
import json
import statistics
import time

import numpy as np

from tidem.engine import backend


def scene(n, box, r_min, r_max, seed=0):
    rng = np.random.default_rng(seed)
    radii = rng.uniform(r_min, r_max, n)
    centres = rng.uniform(0, 1, (n, 3)) * np.asarray(box)
    return centres, radii


def snapshot_of(centres, radii, box):
    return {"position": centres, "radius": radii, "clump": np.full(len(radii), -1), "width": np.array(box[1]),
            "floor_z": np.array(0.0), "shear_plane_z": np.array(box[2] / 2), "platen_z": np.array(box[2]),
            "lower_x": np.array([0.0, box[0]]), "upper_x": np.array([0.0, box[0]]), "shear_strain": np.array(0.0)}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--arch", default="cpu")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    backend.init(args.arch)
    from tidem.render.colour import material_colours
    from tidem.render.raster import SphereRaster
    from tidem.render.views import camera_for
    scenes = {"quick (srm-quick box, 1,761 spheres)": (scene(1761, (0.25, 0.25, 0.25), 0.006, 0.016), (0.25, 0.25, 0.25)),
              "paper scale (168,676 spheres)": (scene(168676, (0.6, 0.6, 0.8), 0.003, 0.009), (0.6, 0.6, 0.8))}
    for name, ((centres, radii), box) in scenes.items():
        snap = snapshot_of(centres, radii, box)
        for view in ("3d", "section"):
            camera, clip = camera_for(snap, view, 640)
            shown = np.abs(centres[:, 1] - box[1] / 2) < radii if view == "section" else np.ones(len(radii), bool)
            raster = SphereRaster(camera.width, camera.height, int(shown.sum()))
            colours = material_colours(snap["clump"])[shown]
            times = []
            for _ in range(args.repeat + 1):
                t = time.perf_counter()
                raster.render(camera, centres[shown], radii[shown], colours, clip, section=view == "section")
                times.append(time.perf_counter() - t)
            print(json.dumps({"scene": name, "view": view, "arch": args.arch, "pixels": [camera.width, camera.height],
                              "spheres_drawn": int(shown.sum()), "first_frame_s": round(times[0], 3),
                              "frame_s_median": round(statistics.median(times[1:]), 4)}))


if __name__ == "__main__":
    main()
