"""Sphere packing text files, YADE-compatible.

One sphere a line: ``x y z r`` (metres, whitespace separated) and an optional
fifth column, the clump id (-1 or absent: a free sphere). Lines starting with
``#`` are ignored on reading; files are written without comments, so YADE's
``SpherePack.load`` reads them unchanged. Writes are atomic (temporary file,
then rename).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tidem.io.atomic import atomic_path


@dataclass
class Packing:
    """centers (N, 3) m, radii (N,) m, clump ids (N,) (-1 = free sphere)."""

    centers: np.ndarray
    radii: np.ndarray
    clumps: np.ndarray

    def __post_init__(self):
        self.centers = np.asarray(self.centers, float).reshape(-1, 3)
        self.radii = np.asarray(self.radii, float).reshape(-1)
        self.clumps = (np.full(len(self.radii), -1, np.int64) if self.clumps is None
                       else np.asarray(self.clumps, np.int64).reshape(-1))
        if not len(self.centers) == len(self.radii) == len(self.clumps):
            raise ValueError("centers, radii and clumps must have the same length")

    def __len__(self) -> int:
        return len(self.radii)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners (m) of the box enclosing every sphere."""
        r = self.radii[:, None]
        return (self.centers - r).min(axis=0), (self.centers + r).max(axis=0)

    def in_cell_order(self) -> Packing:
        """The same spheres in :func:`cell_order` (contact partners end up near each other in
        memory, which speeds the contact loop of large samples); clump ids are renumbered in
        their new order."""
        order = cell_order(self.centers, self.radii, self.clumps)
        clumps = self.clumps[order]
        members = clumps >= 0
        _, first, renumbered = np.unique(clumps[members], return_index=True, return_inverse=True)
        clumps[members] = np.argsort(np.argsort(first))[renumbered]
        return Packing(self.centers[order], self.radii[order], clumps)


def cell_order(centers: np.ndarray, radii: np.ndarray, clumps: np.ndarray) -> np.ndarray:
    """The permutation that sorts bodies (free spheres; clumps kept whole, members in their
    order) by the grid cell, of side the largest diameter, of their centre (x, then y, then
    z), and within a cell by the centre's coordinates: new position k holds sphere order[k].
    The sorted order depends on where the bodies are, not on the order they are given in
    (only exact duplicates keep their given order), so sorting again gives the identity."""
    n = len(radii)
    body = np.where(clumps < 0, -1 - np.arange(n), clumps)
    _, inverse = np.unique(body, return_inverse=True)
    centre = np.zeros((inverse.max() + 1, 3))
    np.add.at(centre, inverse, centers)
    centre /= np.bincount(inverse)[:, None]
    first = np.full(len(centre), n)
    np.minimum.at(first, inverse, np.arange(n))
    cell = np.floor((centre - centre.min(axis=0)) / (2.0 * radii.max())).astype(np.int64)
    rank = np.empty(len(centre), np.int64)
    rank[np.lexsort((first, centre[:, 2], centre[:, 1], centre[:, 0], cell[:, 2], cell[:, 1], cell[:, 0]))] = \
        np.arange(len(centre))
    return np.lexsort((np.arange(n), rank[inverse]))


def read_packing(path: str | os.PathLike) -> Packing:
    """Read a packing file; errors name the file and the line."""
    rows = []
    with open(path) as fh:
        for lineno, line in enumerate(fh, 1):
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            parts = text.split()
            if len(parts) not in (4, 5):
                raise ValueError(f"{path}:{lineno}: expected 'x y z r [clump]', got {len(parts)} columns")
            try:
                values = [float(p) for p in parts]
            except ValueError:
                raise ValueError(f"{path}:{lineno}: not a number in {text!r}") from None
            if not values[3] > 0:
                raise ValueError(f"{path}:{lineno}: radius must be > 0 m (got {values[3]})")
            rows.append(values + ([-1.0] if len(values) == 4 else []))
    if not rows:
        raise ValueError(f"{path}: no spheres in the file")
    data = np.array(rows)
    clumps = data[:, 4]
    if np.any(clumps != np.round(clumps)):
        raise ValueError(f"{path}: the clump id column must hold integers")
    return Packing(data[:, :3], data[:, 3], clumps.astype(np.int64))


def write_packing(path: str | os.PathLike, packing: Packing) -> None:
    """Write atomically; the clump column only if some sphere belongs to a clump."""
    path = Path(path)
    with_clumps = bool(np.any(packing.clumps >= 0))
    with atomic_path(path) as tmp, open(tmp, "w") as fh:
        for c, r, k in zip(packing.centers, packing.radii, packing.clumps):
            line = f"{c[0]:.17g} {c[1]:.17g} {c[2]:.17g} {r:.17g}"
            fh.write(line + (f" {int(k)}\n" if with_clumps else "\n"))
