"""Reading the state back: numpy copies of the simulation's fields, in SI units.

Callers read the state through these methods (never the Taichi fields): positions (m),
velocities (m/s), forces (N), contact tables, clump states, wall forces, and the derived
unbalanced force and kinetic energy. Spheres come back in the scene's order and contacts
name the scene's sphere ids, whatever order the engine keeps them in
(``Simulation.sphere_order``, tidem/engine/fields.py).
"""
import math

import numpy as np
import taichi as ti

from tidem.engine import field_copy


class StateReadback:
    """The read-back methods (a part of :class:`tidem.engine.simulation.Simulation`)."""

    def wall_velocities(self) -> np.ndarray:
        """(B, 3) current wall velocities (m/s)."""
        return self._per_wall(self.wall_velocity)

    def wall_forces(self) -> np.ndarray:
        """(B, 3) net force (N) the spheres exert on each wall body, from the last step."""
        return self._per_wall(self.wall_force)

    def wall_torques(self) -> np.ndarray:
        """(B, 3) net torque (N m) on each wall body about its (moving) reference point."""
        return self._per_wall(self.wall_torque)

    def wall_displacements(self) -> np.ndarray:
        """(B, 3) displacement (m) of each wall body since the start."""
        return self._per_wall(self.wall_displacement)

    def _in_scene_order(self, field) -> np.ndarray:
        """A per-sphere field's values, sphere i of the scene in row i."""
        return field.to_numpy()[self.sphere_rank]

    def _per_wall(self, field) -> np.ndarray:
        """A per-wall field's values, wall b of the scene in row b."""
        return field.to_numpy()[: len(self.wall_names)]

    def _per_clump(self, *fields) -> list[np.ndarray]:
        """Per-clump fields' values, clump c of the scene in row c, in one read."""
        return [values[: self.n_clumps] for values in self._read(*fields)]

    def positions(self) -> np.ndarray:
        return self._in_scene_order(self.position)

    def velocities(self) -> np.ndarray:
        return self._in_scene_order(self.velocity)

    def angular_velocities(self) -> np.ndarray:
        return self._in_scene_order(self.angular_velocity)

    def rotations(self) -> np.ndarray:
        """(N, 3) cumulative rotation vectors, sum of w dt (rad)."""
        return self._in_scene_order(self.rotation)

    def orientations(self) -> np.ndarray:
        """(N, 4) unit quaternions (w, x, y, z)."""
        return self._in_scene_order(self.orientation)

    def forces(self) -> np.ndarray:
        """(N, 3) contact force (N) on each sphere from the last step (gravity excluded)."""
        return self._in_scene_order(self.force)

    def torques(self) -> np.ndarray:
        return self._in_scene_order(self.torque)

    def radii(self) -> np.ndarray:
        return self._in_scene_order(self.radius)

    def masses(self) -> np.ndarray:
        return self._in_scene_order(self.mass)

    def inertias(self) -> np.ndarray:
        return self._in_scene_order(self.inertia)

    def clump_ids(self) -> np.ndarray:
        """(N,) the clump each sphere belongs to, -1 for a free sphere (and for the members of
        a released clump)."""
        return self._in_scene_order(self.clump)

    def _read(self, *fields) -> list[np.ndarray]:
        """The fields' values (as to_numpy gives them), copied by one kernel (tidem/engine/field_copy.py)."""
        return field_copy.read(fields, self._copy_kernels)

    def _table(self, table, count, *more) -> tuple[np.ndarray, dict, list]:
        """The touching entries of a packed table (its rows fill its first entries in sphere
        order): their spheres and their fields (zeros in the parts the table does not store),
        and the values of the fields `more`, all in one read."""
        stored = table.member_fields()
        counts, *values = self._read(count, *more, *stored.values())
        rows = np.repeat(np.arange(self.n), counts)
        data = {key: value[:len(rows)] for key, value in zip(stored, values[len(more):])}
        for key, field in table.member_fields(stored=False).items():
            data[key] = np.zeros((len(rows),) + field_copy.value_shape(field)[1:], np.int32 if field.dtype == ti.i32 else float)
        live = data["touching"] != 0
        return rows[live], {k: v[live] for k, v in data.items()}, values[:len(more)]

    def contacts(self) -> dict[str, np.ndarray]:
        """Current sphere-sphere contacts: id1 < id2 (the scene's sphere ids), normal (1 to 2),
        normal_force (N, > 0 compression), shear_force, bending_moment, twisting_moment, bonded."""
        rows, d, _ = self._table(self.sphere_contacts, self.sphere_count)
        id1, id2 = self.sphere_order[rows], self.sphere_order[d["partner"]]
        # a pair the engine holds the other way round: body 1 and body 2 swap, so the normal,
        # the shear force and the bending moment change sign (tidem/engine/contact_law.py)
        sign = np.where(id1 < id2, 1.0, -1.0)[:, None]
        return {"id1": np.minimum(id1, id2), "id2": np.maximum(id1, id2), "normal": sign * d["normal"],
                "normal_force": d["normal_force"], "shear_force": sign * d["shear_force"],
                "bending_moment": sign * d["bending_moment"], "twisting_moment": d["twisting_moment"],
                "bonded": d["bonded"].astype(bool)}

    def wall_contacts_table(self) -> dict[str, np.ndarray]:
        """Current sphere-wall contacts: sphere, wall (body index), face, normal (wall to
        sphere), normal_force, shear_force, bending_moment, twisting_moment, bonded."""
        rows, d, (face_body,) = self._table(self.wall_contacts, self.wall_count, self.face_body)
        return {"sphere": self.sphere_order[rows], "wall": face_body[d["partner"]], "face": d["partner"], "normal": d["normal"],
                "normal_force": d["normal_force"], "shear_force": d["shear_force"],
                "bending_moment": d["bending_moment"], "twisting_moment": d["twisting_moment"],
                "bonded": d["bonded"].astype(bool)}

    def clump_state(self) -> dict[str, np.ndarray]:
        """Per clump: position (centre of mass, m), velocity, angular_velocity (global,
        rad/s), angular_momentum (N m s), orientation (w, x, y, z), rotation (cumulative
        rotation vector, rad), mass (kg), principal_inertia (kg m2)."""
        names = {"position": self.clump_position, "velocity": self.clump_velocity,
                 "angular_velocity": self.clump_angular_velocity, "angular_momentum": self.clump_angular_momentum,
                 "orientation": self.clump_orientation, "rotation": self.clump_rotation, "mass": self.clump_mass,
                 "principal_inertia": self.clump_inertia}
        return dict(zip(names, self._per_clump(*names.values())))

    def packing(self):
        """The current spheres as a Packing (clump ids in the fifth column)."""
        from tidem.io.packing import Packing
        return Packing(self.positions(), self.radii(), self.clump_ids())

    def largest_overlap(self) -> float:
        """The largest overlap of two touching spheres over the smaller radius (-), 0 without
        contacts: how far the contact stiffness lets the grains press into each other."""
        c = self.contacts()
        touching = c["normal_force"] > 0
        if not touching.any():
            return 0.0
        i, j = c["id1"][touching], c["id2"][touching]
        x, r = self.positions(), self.radii()
        overlap = r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)
        return float(np.max(overlap / np.minimum(r[i], r[j])))

    def unbalanced_force(self) -> float:
        """YADE's unbalancedForce over the free spheres (-): mean |contact force +
        weight| / mean |contact force| over the contacts; inf with no contacts."""
        free = self.clump_ids() < 0
        net = self.forces()[free] + self.masses()[free, None] * np.asarray(self.scene.gravity)
        c = self.contacts()
        if not len(c["normal_force"]) or not free.any():
            return math.inf
        contact = np.linalg.norm(c["normal_force"][:, None] * c["normal"] + c["shear_force"], axis=1)
        return float(np.mean(np.linalg.norm(net, axis=1)) / max(np.mean(contact), 1e-300))

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy (J) of free spheres and clumps (not
        the released ones), real masses."""
        free = self.clump_ids() < 0
        m, inertia = self.masses()[free], self.inertias()[free]
        v, w = self.velocities()[free], self.angular_velocities()[free]
        energy = 0.5 * np.sum(m * np.sum(v * v, 1)) + 0.5 * np.sum(inertia * np.sum(w * w, 1))
        if self.n_clumps:
            c = self.clump_state()
            whole = self._per_clump(self.member_count)[0] > 0
            energy += 0.5 * np.sum((c["mass"] * np.sum(c["velocity"] ** 2, 1))[whole])
            energy += 0.5 * np.sum(np.sum(c["angular_momentum"] * c["angular_velocity"], 1)[whole])
        return float(energy)
