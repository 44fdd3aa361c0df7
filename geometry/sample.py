"""Soil and soil-rock mixture (S-RM) samples for the direct shear box, built from a case.

Steps (all from the case's seed, so a build is deterministic):
1. rock blocks (random convex polyhedra) drawn to the rock content and gradation;
2. the blocks placed without overlap in a tall deposition domain over the box
   footprint, each filled with non-overlapping member spheres;
3. a loose cloud of soil spheres around them (radii uniform), as many as fill the
   box (L x W x H) at the target void ratio once the blocks' volume is taken out;
4. compaction (`[soil] preparation = "deposition"`) under gravity and a servo
   platen with the preparation friction,
   stopping at the box height (the target void ratio) or, when the target is
   denser than the material can go, at rest under the preparation stress;
   then the soil is scaled to what fills the box at the void ratio reached and
   compacted once more (the report says the target was missed); what still
   stands above H is trimmed (soil spheres with centres above H, blocks with
   centroids above H). With `preparation = "growth"`, steps 2-4 are radius growth
   instead (geometry/growth.py): the blocks placed in the box itself, the soil cloud
   around them at a fraction of the radii, grown to full size under gravity (the
   rigid blocks keep theirs) and settled; when the target is denser than the growth
   can go (it jams), the lid rises under the preparation stress and the sample is trimmed
   at H, the densest this preparation makes.

Rock content is block volume / sample volume (L W H). The void ratio is
(sample volume - solid volume) / solid volume, solids being the soil spheres
and the block polyhedra (the parts below H); the soil matrix void ratio leaves
the blocks out of both.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import trimesh
from scipy.spatial import ConvexHull

from geometry.cloud import random_cloud
from geometry.compaction import Clump, Compacted, compact
from geometry.filling import fill_polyhedron, protrusion
from geometry.gradation import Gradation, draw_blocks
from geometry.growth import grow
from geometry.packing_file import checked_packing, coordination_number, file_digest, hull_blocks, packing_path
from geometry.placement import PlacementError, place_blocks
from geometry.polyhedra import BlockShape, block_size, equivalent_diameter, random_polyhedron
from tidem.case import Case
from tidem.case_scene import preparation_materials, preparation_stress
from tidem.io.packing import Packing, read_packing, write_packing

SAMPLE_FORMAT = 2  # bump when a change to the builder changes the samples it makes
CLOUD_SOLID_FRACTION = 0.22  # loose enough for random sequential addition
VOID_RATIO_TOLERANCE = 0.01  # a sample within it of its target void ratio has reached it
LID_RISE_MAX = 0.02  # a jammed growth whose lid rose by more (of the box height) is grown again with less soil


@dataclass
class Sample:
    """Spheres (rock members carry their block's clump id 0..K-1), the blocks'
    polyhedra in their final pose, and the build report."""

    packing: Packing
    blocks: list[trimesh.Trimesh]
    report: dict

    @property
    def block_volumes(self) -> np.ndarray:
        return np.array([b.volume for b in self.blocks])


def gradation_of(case: Case) -> Gradation:
    rock = case.rock
    if rock.distribution == "sieve":
        return Gradation(rock.sieve_sizes, rock.passing_percent)
    return Gradation.named(rock.distribution, rock.size_min, rock.size_max)


def sphere_volume_below(centers: np.ndarray, radii: np.ndarray, height: float) -> float:
    """Total volume (m3) of the parts of the spheres below z = height."""
    h = np.clip(height - (centers[:, 2] - radii), 0.0, 2 * radii)  # cap height from the bottom
    return float(np.sum(math.pi * h ** 2 * (3 * radii - h) / 3))


def block_volume_below(mesh: trimesh.Trimesh, height: float) -> float:
    """Volume (m3) of the part of a convex block below z = height (the hull of its
    vertices below and its edges' crossings of the plane)."""
    lo, hi = mesh.bounds[:, 2]
    if height >= hi:
        return float(mesh.volume)
    if height <= lo:
        return 0.0
    v = mesh.vertices
    a, b = v[mesh.edges_unique[:, 0]], v[mesh.edges_unique[:, 1]]
    crossing = (a[:, 2] - height) * (b[:, 2] - height) < 0
    t = (height - a[crossing, 2]) / (b[crossing, 2] - a[crossing, 2])
    points = np.vstack([v[v[:, 2] <= height], a[crossing] + t[:, None] * (b[crossing] - a[crossing])])
    return float(ConvexHull(points).volume)


def build_sample(case: Case, progress=None) -> Sample:
    """Build the case's sample (see the module docstring); progress(message) if given."""
    say = progress or (lambda message: None)
    started = time.perf_counter()
    box, soil, rock = case.box, case.soil, case.rock
    rng = np.random.default_rng(case.test.seed)
    area, volume = box.length * box.width, box.length * box.width * box.height
    rock_volume = rock.content * volume
    shape = BlockShape(rock.vertices_min, rock.vertices_max, rock.elongation, rock.flatness, rock.angularity)
    blocks = []
    if rock_volume > 0:
        say("drawing rock blocks")
        blocks = draw_blocks(gradation_of(case), rock_volume,
                             lambda size: random_polyhedron(rng, size, shape, rock.size_measure), rng)
    block_volume = float(sum(b.volume for b in blocks))
    soil_solid = (volume - block_volume) / (1 + soil.void_ratio)
    cloud_height = (block_volume + soil_solid / CLOUD_SOLID_FRACTION) / area
    say(f"placing {len(blocks)} blocks")
    growth = soil.preparation == "growth"  # the blocks go into the box itself, the soil grows around them
    try:
        blocks = place_blocks(blocks, (0, 0, 0), (box.length, box.width, box.height if growth else cloud_height),
                              rock.clearance, rng)
    except PlacementError as error:
        if not growth:
            raise
        raise PlacementError(f'{error}. [soil] preparation = "growth" places the blocks in the box itself, at '
                             f'random: it needs a box several block sizes wide and a wide grading; "deposition" '
                             f'places them in a taller column') from None
    clumps, protrusions = [], []
    for k, block in enumerate(blocks):
        centers, radii = fill_polyhedron(block, rock.radius_min, rock.radius_max, rng)
        if len(radii) == 0:
            raise RuntimeError(f"block {k} (size {block_size(block, rock.size_measure):.4f} m) holds no sphere "
                               f"of radius {rock.radius_min} m: lower [rock] radius_min or raise the block sizes")
        protrusions.append(protrusion(block, centers, radii))
        clumps.append(Clump(centers, radii, float(block.volume)))
        if k % 50 == 0:
            say(f"filling blocks with spheres: {k + 1} of {len(blocks)}")
    materials = preparation_materials(case)
    cloud_seed = int(rng.integers(2 ** 31))
    geometry_seconds = time.perf_counter() - started
    if growth:
        grown = _grown(case, materials, blocks, clumps, soil_solid, cloud_seed, say)
        return _finished(case, grown, blocks, protrusions, started, geometry_seconds,
                         top=max(case.box.height, grown.platen_height))
    for attempt in (1, 2):
        say(f"loose cloud of soil spheres ({soil_solid:.4g} m3 of solids)")
        cloud = random_cloud((0, 0, 0), (box.length, box.width, cloud_height), (soil.radius_min, soil.radius_max),
                             seed=cloud_seed, obstacles=blocks, solid_volume=soil_solid)
        _check_cloud(cloud, soil_solid)
        say(f"compacting {len(cloud)} soil spheres and {len(clumps)} blocks "
            f"({sum(len(c.radii) for c in clumps)} member spheres)")
        compacted = compact(
            cloud, clumps, box.length, box.width, box.height, *materials,
            interface_friction_deg=rock.interface_friction_deg, stress=preparation_stress(case),
            progress=lambda step, height, err, ratio: say(f"compaction: step {step}, platen {height:.4f} m, " + (
                f"unbalanced force {ratio:.2e}" if math.isfinite(ratio) else "spheres falling, no contacts yet")))
        if compacted.report["platen_at_target_height"] or attempt == 2:
            break
        # the target is denser than this preparation can make: as much soil as fills the box
        # at the void ratio it did reach, then compact again
        soil_solid *= (volume - block_volume) / (area * compacted.platen_height - block_volume)
    compacted.report["passes"] = attempt
    return _finished(case, compacted, blocks, protrusions, started, geometry_seconds)


def _check_cloud(cloud: Packing, soil_solid: float) -> None:
    """RuntimeError when the loose cloud (radii at full size) holds less than soil_solid (m3),
    beyond rounding."""
    missing = soil_solid - float(np.sum(4 / 3 * np.pi * cloud.radii ** 3))
    if missing > 1e-9 * soil_solid:
        raise RuntimeError(f"the loose cloud holds {missing:.3g} m3 less soil than the target ({soil_solid:.3g} m3)")


def _finished(case: Case, compacted: Compacted, blocks: list, protrusions: list, started: float,
              geometry_seconds: float, top: float | None = None) -> Sample:
    """The prepared sample: the blocks moved as their clumps did, what stands above `top` (m,
    default the box height; a grown sample's lid, which rises when it jams) trimmed, and its
    report (times in s since `started`)."""
    top = case.box.height if top is None else top
    for k, block in enumerate(blocks):
        transform = np.eye(4)
        transform[:3, :3], transform[:3, 3] = compacted.rotations[k], compacted.translations[k]
        block.apply_transform(transform)
    packing, blocks = _trimmed(compacted.packing, blocks, top)
    report = _report(case, Sample(packing, blocks, {}), compacted.report, top)
    if protrusions:
        report["protrusion_max"] = max(protrusions)
    report.update({"geometry_seconds": geometry_seconds,
                   "build_seconds": time.perf_counter() - started})
    return Sample(packing, blocks, report)


def _grown(case: Case, materials: tuple, blocks: list, clumps: list[Clump], soil_solid: float, cloud_seed: int,
           say) -> Compacted:
    """Radius growth in the box (geometry/growth.py) around the placed blocks: the soil
    spheres placed at random at CLOUD_SOLID_FRACTION of the space the blocks leave, grown to
    the solid volume of the target void ratio. When that is denser than these spheres pack
    to here, the growth jams and its lid rises under the preparation stress: the sample is
    then the densest this preparation makes. When the lid rose by more than LID_RISE_MAX of
    the box height, the sample is grown once more with the soil that fills the box at the
    void ratio it reached, so that it ends as high as the box."""
    box, soil, rock = case.box, case.soil, case.rock
    space = box.length * box.width * box.height - float(sum(b.volume for b in blocks))
    soil_material, rock_material, wall_material = materials
    for attempt in (1, 2):
        scale = min(1.0, (CLOUD_SOLID_FRACTION * space / soil_solid) ** (1 / 3))
        say(f"random cloud at {scale:.3f} of the radii ({soil_solid:.4g} m3 of solids at full size)")
        cloud = random_cloud((0, 0, 0), (box.length, box.width, box.height),
                             (scale * soil.radius_min, scale * soil.radius_max), seed=cloud_seed,
                             obstacles=blocks, solid_volume=scale ** 3 * soil_solid)
        full = Packing(cloud.centers, cloud.radii / scale, None)
        _check_cloud(full, soil_solid)
        say(f"growing {len(full)} soil spheres around {len(clumps)} blocks")
        grown = grow(full, box.length, box.width, box.height, soil_material, wall_material, start_scale=scale,
                     stress=preparation_stress(case), clumps=clumps, rock_material=rock_material,
                     interface_friction_deg=rock.interface_friction_deg, progress=say)
        grown.report["passes"] = attempt
        if grown.report["jammed_at_scale"] is None:
            return grown
        say(f"growth jammed at {grown.report['jammed_at_scale']:.3f} of the radii: the lid rose to "
            f"{grown.platen_height:.4g} m under the preparation stress")
        if grown.platen_height <= box.height * (1 + LID_RISE_MAX):
            break
        soil_solid *= box.height / grown.platen_height
    return grown


def _trimmed(packing: Packing, blocks: list, height: float) -> tuple[Packing, list]:
    """Drop soil spheres with centres above height and blocks whose centroid is above it."""
    keep_block = np.array([b.centroid[2] <= height for b in blocks], bool)
    clumps = packing.clumps.copy()
    member = clumps >= 0
    keep = packing.centers[:, 2] <= height
    keep[member] = keep_block[clumps[member]]
    clumps[member] = (np.cumsum(keep_block) - 1)[clumps[member]]  # renumbered 0..kept-1
    return (Packing(packing.centers[keep], packing.radii[keep], clumps[keep]),
            [b for b, k in zip(blocks, keep_block) if k])


def _report(case: Case, sample: Sample, compaction: dict, top: float | None = None) -> dict:
    """The sample's report: counts, its height (the highest sphere top, at most `top`, default
    the box height), void ratios over that height, rock content and grading."""
    box, rock = case.box, case.rock
    packing, blocks = sample.packing, sample.blocks
    free = packing.clumps < 0
    height = min(box.height if top is None else top, float(np.max(packing.centers[:, 2] + packing.radii)))
    sample_volume = box.length * box.width * height
    soil = sphere_volume_below(packing.centers[free], packing.radii[free], height)
    rock_below = sum(block_volume_below(b, height) for b in blocks)
    report = {
        "format": SAMPLE_FORMAT, "spheres": len(packing), "soil_spheres": int(free.sum()),
        "rock_spheres": int((~free).sum()), "blocks": len(blocks), "sample_height": height,
        "void_ratio": (sample_volume - soil - rock_below) / (soil + rock_below),
        "soil_matrix_void_ratio": (sample_volume - soil - rock_below) / soil if soil > 0 else None,
        "void_ratio_target": case.soil.void_ratio,
        "compaction": compaction,
    }
    report["void_ratio_reached"] = bool(abs(report["void_ratio"] - case.soil.void_ratio) <= VOID_RATIO_TOLERANCE)
    if blocks:
        volumes = np.array([b.volume for b in blocks])
        sizes = np.array([block_size(b, rock.size_measure) for b in blocks])
        grading = gradation_of(case)
        achieved = grading.passing_of(sizes, volumes)
        fills = block_table(sample)["fill_fraction"]
        report.update({
            "rock_content": rock_below / sample_volume, "rock_content_target": rock.content,
            "grading_sizes": list(grading.sizes), "grading_passing_target": list(grading.passing),
            "grading_passing_achieved": achieved.tolist(),
            "grading_max_deviation_percent": float(np.max(np.abs(achieved - np.asarray(grading.passing)))),
            "fill_fraction_mean": float(np.mean(fills)), "fill_fraction_min": float(np.min(fills)),
        })
    return report


def void_ratio_missed(report: dict) -> str | None:
    """The sentence a report of a missed target void ratio says (None when reached or when
    the packing came from a file): the void ratio built, the target and, after a jammed
    growth, that it is the densest these spheres pack to in this box."""
    if report.get("void_ratio_reached") is not False:
        return None
    said = f"the sample's void ratio {report['void_ratio']:.3f} did not reach the target {report['void_ratio_target']:g}"
    if (report.get("compaction") or {}).get("jammed_at_scale") is not None:
        said += (": the growth jammed, so these spheres pack no denser in this box; a denser target needs a wider "
                 "grading or a box more diameters high")
    return said


def sample_inputs(case: Case) -> dict:
    """What a sample depends on (its cache key is a hash of this): a packing file's contents
    and the keys its checks read, or what a build reads."""
    if case.sample.file:
        radii = ("radius_min", "radius_max")
        return {"format": SAMPLE_FORMAT, "file_sha256": file_digest(case), "translate": case.sample.translate,
                "box": asdict(case.box), "soil": {k: getattr(case.soil, k) for k in radii},
                "rock": {k: getattr(case.rock, k) for k in radii}}
    soil = asdict(case.soil)
    geometric = {k: soil[k] for k in ("radius_min", "radius_max", "void_ratio", "density", "young_mpa", "poisson",
                                      "preparation_friction_deg", "preparation_stress_kpa", "preparation")}
    # the build compacts in the closed box with frictionless walls: the box gap and wall friction do not enter
    box = {k: getattr(case.box, k) for k in ("length", "width", "height")}
    wall = {k: getattr(case.wall, k) for k in ("young_gpa", "poisson")}
    return {"format": SAMPLE_FORMAT, "box": box, "soil": geometric, "rock": asdict(case.rock),
            "wall": wall, "seed": case.test.seed}


def sample_key(case: Case) -> str:
    text = json.dumps(sample_inputs(case), sort_keys=True, default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def write_sample(sample: Sample, directory: Path) -> None:
    """sample.txt (x y z r clump), blocks.csv (a row per block), blocks.npz (the block meshes,
    exact), blocks.obj (the same for viewers), sample.json (the report);
    written to a temporary folder and renamed into place."""
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=directory.parent, prefix=directory.name + ".tmp"))
    write_packing(tmp / "sample.txt", sample.packing)
    block_table(sample).to_csv(tmp / "blocks.csv", index=False)
    if sample.blocks:
        scene = trimesh.Scene({f"block_{k:05d}": b for k, b in enumerate(sample.blocks)})
        scene.export(tmp / "blocks.obj")  # for viewers
        np.savez(tmp / "blocks.npz", vertices=np.vstack([b.vertices for b in sample.blocks]),
                 faces=np.vstack([b.faces for b in sample.blocks]),
                 vertex_counts=[len(b.vertices) for b in sample.blocks],
                 face_counts=[len(b.faces) for b in sample.blocks])
    (tmp / "sample.json").write_text(json.dumps(sample.report, indent=2, default=float))
    for path in tmp.iterdir():
        os.chmod(path, 0o644)
    os.chmod(tmp, 0o755)
    if directory.exists():
        shutil.rmtree(directory)
    os.replace(tmp, directory)


def block_table(sample: Sample) -> pd.DataFrame:
    """One row per block: id, volume, sizes, faces, member spheres, centroid."""
    clumps = sample.packing.clumps
    rows = []
    for k, b in enumerate(sample.blocks):
        members = clumps == k
        rows.append({"block": k, "volume_m3": b.volume, "equivalent_diameter_m": equivalent_diameter(b),
                     "sieve_size_m": block_size(b, "sieve"), "faces": len(b.faces), "vertices": len(b.vertices),
                     "spheres": int(members.sum()),
                     "fill_fraction": float(np.sum(4 / 3 * math.pi * sample.packing.radii[members] ** 3) / b.volume),
                     "x_m": b.centroid[0], "y_m": b.centroid[1], "z_m": b.centroid[2]})
    return pd.DataFrame(rows, columns=["block", "volume_m3", "equivalent_diameter_m", "sieve_size_m", "faces",
                                       "vertices", "spheres", "fill_fraction", "x_m", "y_m", "z_m"])


def read_sample(directory: Path) -> Sample:
    directory = Path(directory)
    packing = read_packing(directory / "sample.txt")
    blocks = read_blocks(directory / "blocks.npz") if (directory / "blocks.npz").exists() else []
    return Sample(packing, blocks, json.loads((directory / "sample.json").read_text()))


def read_blocks(path: Path) -> list[trimesh.Trimesh]:
    """The block meshes of a blocks.npz (write_sample), exactly as written."""
    blocks = []
    with np.load(path) as data:
        v_end, f_end = np.cumsum(data["vertex_counts"]), np.cumsum(data["face_counts"])
        for k in range(len(v_end)):
            v0, f0 = v_end[k] - data["vertex_counts"][k], f_end[k] - data["face_counts"][k]
            blocks.append(trimesh.Trimesh(data["vertices"][v0:v_end[k]], data["faces"][f0:f_end[k]],
                                          process=False))
    return blocks


def sample_from_file(case: Case) -> Sample:
    """The case's ``[sample] file`` packing (geometry.packing_file checks it) as a sample: its
    blocks from the blocks.npz beside the file when that holds one block per clump, else the
    clumps' hulls; the report as for a built sample, its "compaction" naming the file."""
    started = time.perf_counter()
    packing, pressed = checked_packing(case)
    path = packing_path(case)
    count = len(np.unique(packing.clumps[packing.clumps >= 0]))
    npz = path.with_name("blocks.npz")
    blocks = read_blocks(npz) if count and npz.is_file() else []
    from_npz = count > 0 and len(blocks) == count
    if not from_npz:
        blocks = hull_blocks(packing)
    source = {"file": str(path), "blocks": "blocks.npz" if from_npz else ("member hulls" if count else "none"),
              "coordination_number": coordination_number(packing), "translated": case.sample.translate,
              "wall_press": pressed}
    report = _report(case, Sample(packing, blocks, {}), source)
    report.update(void_ratio_target=None, void_ratio_reached=None)  # a given packing has no target
    report["build_seconds"] = time.perf_counter() - started
    return Sample(packing, blocks, report)


def cache_root() -> Path:
    """Sample cache folder: $TIDEM_CACHE/samples, default ~/.cache/tidem/samples."""
    return Path(os.environ.get("TIDEM_CACHE", Path.home() / ".cache" / "tidem")) / "samples"


def cached_sample(case: Case, progress=None) -> tuple[Sample, Path, bool]:
    """The case's sample from the cache, built and stored there when missing.
    Returns the sample, its folder and whether it was built now."""
    directory = cache_root() / f"{case.name}-{sample_key(case)}"
    if (directory / "sample.json").exists():
        return read_sample(directory), directory, False
    sample = sample_from_file(case) if case.sample.file else build_sample(case, progress)
    write_sample(sample, directory)
    return sample, directory, True
