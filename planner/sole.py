"""Curved sole profiles of the paper's Appendix: a flat section with heel and toe arcs.

The sole is described in the foot's x-z plane. Its frame (the *sole frame*) has its origin
on the sole surface, with the flat section running from ``x = -l_heel`` to ``x = l_toe``,
x forward and z up out of the sole. Beyond the flat section the sole curves up in a
circular arc (constant curvature) or a clothoid arc (curvature growing linearly with arc
length from zero, so the foot's angular velocity stays continuous when rolling).

The foot rolls on the ground without slipping. ``d`` is the x coordinate, in the footbase
frame (a frame on the ground under the foot, Section 3.3), of the point where the sole
touches the ground; for a support foot it is the x coordinate of that foot's ZMP, eq. (17).
Rolling without slip means that ``d`` minus the end of the flat section equals the arc
length from the end of the flat section to the contact point. The Appendix gives, as
functions of ``d``:

- ``phi(d)``: the pitch of the foot relative to the footbase (positive: rolling on the toe,
  heel lifted; negative: on the heel arc, toe lifted), a rotation ``R_y(phi)``;
- ``p~(d)`` (:meth:`SoleProfile.contact_point`): the contact point in the sole frame;
- ``p''(d) = [d, 0] - R(-phi(d)) p~(d)`` (:meth:`SoleProfile.foot_offset`): the position of
  the sole-frame origin in the footbase x-z plane. ``R(-phi)`` is the 2-D rotation of x-z
  coordinates that matches ``R_y(phi)`` in 3-D.

In the flat section ``p~(d) = [d, 0]`` (NOTES.md: the Appendix's "p~(d) = 0 otherwise" would
make the foot jump), so ``p''(d) = 0`` and ``phi(d) = 0`` there.

The arc formulas are evaluated past the tips too (no clipping); the planner keeps ``d``
inside ``[d_min, d_max]`` through the pitch limits of eqs. (19)-(20).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import fresnel

#: Tip pitch (rad) used to size an arc whose length is not given.
DEFAULT_TIP_PITCH = math.radians(60.0)


def fresnel_paper(s: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Fresnel integrals in the paper's convention, ``C(s) = int_0^s cos(t^2) dt``, ``S`` likewise.

    scipy's :func:`scipy.special.fresnel` integrates ``cos(pi t^2 / 2)``, so
    ``C_paper(s) = sqrt(pi/2) C_scipy(s sqrt(2/pi))`` (NOTES.md).

    Returns:
        ``(C, S)``, arrays of the shape of ``s``.
    """
    s = np.asarray(s, dtype=float)
    k = math.sqrt(math.pi / 2.0)
    s_sc, c_sc = fresnel(s / k)
    return k * c_sc, k * s_sc


def rot_xz(phi: ArrayLike) -> np.ndarray:
    """``R(-phi)`` of the Appendix: ``R_y(phi)`` acting on ``[x, z]`` coordinates.

    Returns:
        (..., 2, 2) rotation matrices ``[[cos, sin], [-sin, cos]]``.
    """
    phi = np.asarray(phi, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)


@dataclass(frozen=True)
class SoleProfile:
    """Common part of the sole profiles: the flat section and the sole's extent.

    Attributes:
        l_heel: length of the flat section behind the sole-frame origin (m).
        l_toe: length of the flat section ahead of the sole-frame origin (m).
        width: width of the sole across the foot (m), centred on the sole frame.
        heel_arc_length: arc length of the heel curve, from the flat section to the heel tip
            (m); ``None`` sizes it so that the tip pitch is 60 deg.
        toe_arc_length: likewise for the toe curve (m).
    """

    kind: ClassVar[str] = ""
    l_heel: float
    l_toe: float
    width: float
    heel_arc_length: float | None = field(default=None, kw_only=True)
    toe_arc_length: float | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        for name in ("l_heel", "l_toe"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0 m, got {getattr(self, name)!r}")
        if not self.width > 0.0:
            raise ValueError(f"width must be > 0 m, got {self.width!r}")
        self._check_arc_params()
        if self.heel_arc_length is None:
            object.__setattr__(self, "heel_arc_length", self._arc_length_for("heel"))
        if self.toe_arc_length is None:
            object.__setattr__(self, "toe_arc_length", self._arc_length_for("toe"))
        for name in ("heel_arc_length", "toe_arc_length"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0 m, got {getattr(self, name)!r}")

    # -- to be provided by each arc kind ------------------------------------------------
    def _check_arc_params(self) -> None:
        raise NotImplementedError

    def _arc_length_for(self, side: str, pitch: float = DEFAULT_TIP_PITCH) -> float:
        """Arc length (m, >= 0) at which the ``side`` arc reaches pitch magnitude ``pitch``."""
        raise NotImplementedError

    def _arc_pitch(self, s: np.ndarray, side: str) -> np.ndarray:
        """Pitch magnitude (rad, >= 0) after rolling arc length ``s >= 0`` onto ``side``."""
        raise NotImplementedError

    def _arc_slope(self, s: np.ndarray, side: str) -> np.ndarray:
        """d(pitch magnitude)/ds, that is the curvature, at arc length ``s >= 0``."""
        raise NotImplementedError

    def _arc_point(self, s: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
        """Point of the arc at arc length ``s >= 0``, relative to the end of the flat section.

        Returns ``(dx, z)`` with ``dx >= 0`` measured away from the flat section.
        """
        raise NotImplementedError

    # -- shared geometry ------------------------------------------------------------------
    @property
    def d_min(self) -> float:
        """Heel tip: the smallest contact coordinate on the sole (m)."""
        assert self.heel_arc_length is not None  # sized in __post_init__
        return -self.l_heel - self.heel_arc_length

    @property
    def d_max(self) -> float:
        """Toe tip: the largest contact coordinate on the sole (m)."""
        assert self.toe_arc_length is not None  # sized in __post_init__
        return self.l_toe + self.toe_arc_length

    @property
    def max_pitch_toe(self) -> float:
        """Pitch (rad, > 0) when the foot rests on its toe tip."""
        return float(self.phi(self.d_max))

    @property
    def max_pitch_heel(self) -> float:
        """Pitch magnitude (rad, > 0) when the foot rests on its heel tip."""
        return float(-self.phi(self.d_min))

    @property
    def length(self) -> float:
        """Extent of the sole along x, heel tip to toe tip (m)."""
        p = self.contact_point(np.array([self.d_min, self.d_max]))
        return float(p[1, 0] - p[0, 0])

    def _split(self, d: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        d = np.asarray(d, dtype=float)
        s_toe = np.maximum(d - self.l_toe, 0.0)
        s_heel = np.maximum(-self.l_heel - d, 0.0)
        return d, s_toe, s_heel, (d > self.l_toe)

    def phi(self, d: ArrayLike) -> np.ndarray:
        """Pitch of the foot (rad) when its contact point is at ``d`` (Appendix)."""
        d, s_toe, s_heel, _ = self._split(d)
        return self._arc_pitch(s_toe, "toe") - self._arc_pitch(s_heel, "heel")

    def dphi_dd(self, d: ArrayLike) -> np.ndarray:
        """Derivative of :meth:`phi` with respect to ``d`` (rad/m), the sole's curvature."""
        d, s_toe, s_heel, toe = self._split(d)
        heel = d < -self.l_heel
        return np.where(
            toe, self._arc_slope(s_toe, "toe"), np.where(heel, self._arc_slope(s_heel, "heel"), 0.0)
        )

    def contact_point(self, d: ArrayLike) -> np.ndarray:
        """Contact point ``p~(d)`` in the sole frame (Appendix).

        Returns:
            (..., 2) array ``[x, z]``.
        """
        d, s_toe, s_heel, toe = self._split(d)
        heel = d < -self.l_heel
        dx_t, z_t = self._arc_point(s_toe, "toe")
        dx_h, z_h = self._arc_point(s_heel, "heel")
        x = np.where(toe, self.l_toe + dx_t, np.where(heel, -self.l_heel - dx_h, d))
        z = np.where(toe, z_t, np.where(heel, z_h, 0.0))
        return np.stack([x, z], -1)

    def foot_offset(self, d: ArrayLike) -> np.ndarray:
        """Sole-frame origin in the footbase x-z plane, ``p''(d)`` (Appendix).

        Returns:
            (..., 2) array ``[x, z]``; zero while ``d`` is in the flat section.
        """
        d = np.asarray(d, dtype=float)
        r = rot_xz(self.phi(d))
        p = self.contact_point(d)
        return np.stack([d, np.zeros_like(d)], -1) - np.einsum("...ij,...j->...i", r, p)

    def phi_inv_toe(self, phi: ArrayLike) -> np.ndarray:
        """Contact coordinate ``d >= l_toe`` at which the toe arc gives pitch ``phi >= 0``.

        ``phi_inv_toe(0) = l_toe``, the front end of the flat section (eq. (20)).
        """
        phi = np.asarray(phi, dtype=float)
        if np.any(phi < 0.0):
            raise ValueError("phi_inv_toe takes pitches >= 0")
        return self.l_toe + self._arc_length_inv(phi, "toe")

    def phi_inv_heel(self, phi: ArrayLike) -> np.ndarray:
        """Contact coordinate ``d <= -l_heel`` at which the heel arc gives pitch ``phi <= 0``.

        ``phi_inv_heel(0) = -l_heel``, the rear end of the flat section (eq. (20)).
        """
        phi = np.asarray(phi, dtype=float)
        if np.any(phi > 0.0):
            raise ValueError("phi_inv_heel takes pitches <= 0")
        return -self.l_heel - self._arc_length_inv(-phi, "heel")

    def phi_inv(self, phi: ArrayLike) -> np.ndarray:
        """Inverse of :meth:`phi`: toe side for ``phi > 0``, heel side for ``phi < 0``, 0 at 0."""
        phi = np.asarray(phi, dtype=float)
        toe = self.l_toe + self._arc_length_inv(np.maximum(phi, 0.0), "toe")
        heel = -self.l_heel - self._arc_length_inv(np.maximum(-phi, 0.0), "heel")
        return np.where(phi > 0.0, toe, np.where(phi < 0.0, heel, 0.0))

    def _arc_length_inv(self, pitch: np.ndarray, side: str) -> np.ndarray:
        raise NotImplementedError

    def outline(self, n_per_arc: int = 32) -> np.ndarray:
        """The sole curve in the sole frame, from the heel tip to the toe tip.

        Args:
            n_per_arc: number of points on each arc (the flat section adds its two ends).

        Returns:
            (2 * n_per_arc, 2) array of ``[x, z]`` points, x increasing.
        """
        heel = np.linspace(self.d_min, -self.l_heel, n_per_arc)
        toe = np.linspace(self.l_toe, self.d_max, n_per_arc)
        return self.contact_point(np.concatenate([heel, toe]))

    def params(self) -> dict[str, float | str]:
        """The profile's parameters as plain values (for logs and mesh names)."""
        out: dict[str, float | str] = {"kind": self.kind}
        for f in self.__dataclass_fields__:
            out[f] = getattr(self, f)
        return out


@dataclass(frozen=True)
class CircularSole(SoleProfile):
    """Flat section with circular heel and toe arcs (Appendix, circular case).

    Attributes:
        r_heel: radius of the heel arc (m).
        r_toe: radius of the toe arc (m).
    """

    kind: ClassVar[str] = "circular"
    r_heel: float = field(default=0.08, kw_only=True)
    r_toe: float = field(default=0.09, kw_only=True)

    def _check_arc_params(self) -> None:
        for name in ("r_heel", "r_toe"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0 m, got {getattr(self, name)!r}")

    def _r(self, side: str) -> float:
        return self.r_toe if side == "toe" else self.r_heel

    def _arc_length_for(self, side: str, pitch: float = DEFAULT_TIP_PITCH) -> float:
        return self._r(side) * pitch

    def _arc_pitch(self, s: np.ndarray, side: str) -> np.ndarray:
        # phi = (d - l_toe) / r_toe, phi = (d + l_heel) / r_heel (Appendix)
        return s / self._r(side)

    def _arc_slope(self, s: np.ndarray, side: str) -> np.ndarray:
        return np.full_like(s, 1.0 / self._r(side))

    def _arc_point(self, s: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
        r = self._r(side)
        a = s / r
        return r * np.sin(a), r * (1.0 - np.cos(a))

    def _arc_length_inv(self, pitch: np.ndarray, side: str) -> np.ndarray:
        return self._r(side) * pitch


@dataclass(frozen=True)
class ClothoidSole(SoleProfile):
    """Flat section with clothoid heel and toe arcs (Appendix, clothoid case).

    The curvature grows linearly with the arc length s from the flat section,
    ``kappa(s) = kappa_toe * s``, so the pitch is ``kappa_toe s^2 / 2``.

    Attributes:
        kappa_heel: rate of change of curvature of the heel arc (rad/m^2).
        kappa_toe: rate of change of curvature of the toe arc (rad/m^2).
    """

    kind: ClassVar[str] = "clothoid"
    kappa_heel: float = field(default=180.0, kw_only=True)
    kappa_toe: float = field(default=180.0, kw_only=True)

    def _check_arc_params(self) -> None:
        for name in ("kappa_heel", "kappa_toe"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0 rad/m^2, got {getattr(self, name)!r}")

    def _k(self, side: str) -> float:
        return self.kappa_toe if side == "toe" else self.kappa_heel

    def _arc_length_for(self, side: str, pitch: float = DEFAULT_TIP_PITCH) -> float:
        return math.sqrt(2.0 * pitch / self._k(side))

    def _arc_pitch(self, s: np.ndarray, side: str) -> np.ndarray:
        # phi = kappa_toe (d - l_toe)^2 / 2, phi = -kappa_heel (d + l_heel)^2 / 2 (Appendix)
        return 0.5 * self._k(side) * s**2

    def _arc_slope(self, s: np.ndarray, side: str) -> np.ndarray:
        return self._k(side) * s

    def _arc_point(self, s: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
        # p~ = l_toe + sqrt(2/kappa) [C, S](sqrt(kappa/2) (d - l_toe)) (Appendix)
        k = self._k(side)
        c, sn = fresnel_paper(math.sqrt(k / 2.0) * s)
        scale = math.sqrt(2.0 / k)
        return scale * c, scale * sn

    def _arc_length_inv(self, pitch: np.ndarray, side: str) -> np.ndarray:
        return np.sqrt(2.0 * pitch / self._k(side))


#: Sole kinds by the name scenario files use.
SOLE_KINDS: dict[str, type[SoleProfile]] = {"circular": CircularSole, "clothoid": ClothoidSole}


def make_sole(kind: str, **params: float) -> SoleProfile:
    """Build a sole profile by kind name (``"circular"`` or ``"clothoid"``).

    Raises:
        ValueError: unknown kind (the message lists the kinds) or a bad parameter.
    """
    try:
        cls = SOLE_KINDS[kind]
    except KeyError:
        raise ValueError(
            f"unknown sole kind {kind!r}; choose one of {', '.join(sorted(SOLE_KINDS))}"
        ) from None
    allowed = set(cls.__dataclass_fields__)
    unknown = sorted(set(params) - allowed)
    if unknown:
        raise ValueError(
            f"unknown {kind} sole parameter(s) {', '.join(unknown)}; "
            f"allowed: {', '.join(sorted(allowed))}"
        )
    return cls(**params)
