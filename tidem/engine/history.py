"""A packed table of contact histories, stored in the parts a scene's law can use.

Every entry has its frictional part (partner, touching, normal, normal and shear
force: 64 bytes); the moment part (bending and twisting moments) and the bond part
(bonded, adhesions, plastic normal displacement) get storage only when some material
pair of the scene has the moment law or may bond. A law without them would carry
zeros there forever; leaving them out halves the bytes a step moves per contact (64
instead of 124, read and written back) without changing a bit of the result. Kernels
see whole :class:`ContactHistory` values through :meth:`HistoryTable.load` and
:meth:`HistoryTable.store`.
"""
import taichi as ti

from tidem.engine.types import ContactHistory, real, vec3


@ti.dataclass
class FrictionalPart:
    """partner, touching, normal, normal_force, shear_force of ContactHistory."""

    partner: ti.i32
    touching: ti.i32
    normal: vec3
    normal_force: real
    shear_force: vec3


@ti.dataclass
class MomentPart:
    """bending_moment, twisting_moment of ContactHistory."""

    bending_moment: vec3
    twisting_moment: real


@ti.dataclass
class BondPart:
    """bonded, normal_adhesion, shear_adhesion, plastic_normal_disp of ContactHistory."""

    bonded: ti.i32
    normal_adhesion: real
    shear_adhesion: real
    plastic_normal_disp: real


PARTS = {"frictional": FrictionalPart, "moment": MomentPart, "bond": BondPart}


@ti.data_oriented
class HistoryTable:
    """`capacity` contact histories; `moments` / `bonds`: whether the scene's law can
    give an entry moments / a bond (the parts are stored only then)."""

    def __init__(self, capacity: int, moments: bool, bonds: bool):
        self.capacity = int(capacity)
        self.moments, self.bonds = bool(moments), bool(bonds)
        self.stored = {"frictional": True, "moment": self.moments, "bond": self.bonds}
        self.parts = {name: PARTS[name].field(shape=self.capacity if self.stored[name] else 1) for name in PARTS}
        self.frictional, self.moment, self.bond = (self.parts[name] for name in PARTS)

    @ti.func
    def load(self, e) -> ContactHistory:
        """Entry e as a whole history (zeros in the parts that are not stored)."""
        f = self.frictional[e]
        h = ContactHistory(partner=f.partner, touching=f.touching, normal=f.normal, normal_force=f.normal_force,
                           shear_force=f.shear_force)
        if ti.static(self.moments):
            m = self.moment[e]
            h.bending_moment = m.bending_moment
            h.twisting_moment = m.twisting_moment
        if ti.static(self.bonds):
            b = self.bond[e]
            h.bonded = b.bonded
            h.normal_adhesion = b.normal_adhesion
            h.shear_adhesion = b.shear_adhesion
            h.plastic_normal_disp = b.plastic_normal_disp
        return h

    @ti.func
    def store(self, e, h: ContactHistory):
        """Write history h to entry e (only the stored parts)."""
        self.frictional[e] = FrictionalPart(partner=h.partner, touching=h.touching, normal=h.normal,
                                            normal_force=h.normal_force, shear_force=h.shear_force)
        if ti.static(self.moments):
            self.moment[e] = MomentPart(bending_moment=h.bending_moment, twisting_moment=h.twisting_moment)
        if ti.static(self.bonds):
            self.bond[e] = BondPart(bonded=h.bonded, normal_adhesion=h.normal_adhesion,
                                    shear_adhesion=h.shear_adhesion, plastic_normal_disp=h.plastic_normal_disp)

    @ti.func
    def partner(self, e):
        return self.frictional[e].partner

    def member_fields(self, stored: bool = True) -> dict:
        """Every ContactHistory member's field, by name, of the parts that are stored (or, with
        stored False, of those that are not)."""
        return {key: part.get_member_field(key) for name, part in self.parts.items() if self.stored[name] == stored
                for key in part.keys}
