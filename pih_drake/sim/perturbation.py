"""Grasp perturbation of one episode: where the pipe really sits in the gripper.

The paper (section 5.2): each offset is drawn from N(0, 0.35 mm), "if this value exceeds
plus/minus one standard deviation a new draw is made ... This results in a maximum translation
of +-0.49 mm". The pipe is displaced in the gripper along its own two axes perpendicular to its
length (x_P and y_P of the end-face frame P), each offset drawn independently and redrawn while
its magnitude exceeds a bound. Two readings of that bound are named (``RULES``):

- ``per_axis_sigma`` (the default, ``DEFAULT_RULE``: the paper's sentence read literally): each
  axis is redrawn while |offset| > ``bound_sigma`` x sigma; with ``bound_sigma`` = 1 the largest
  offset per axis is 0.35 mm and the largest radial offset sqrt(2) x 0.35 = 0.495 mm, which is
  the paper's "maximum translation of +-0.49 mm" read as the radial maximum. About 5 % of the
  episodes are then displaced radially by more than the 0.4 mm clearance.
- ``per_axis_mm`` (the rule of every pih_drake run made before the default changed, kept by
  name): each axis is redrawn while |offset| > ``max_mm`` = 0.49 mm, reading "+-0.49 mm" as the
  per-axis bound; the radial offset then reaches 0.69 mm, further than the paper says, and
  about 32 % of the episodes exceed the clearance.

The draw comes from a generator seeded by the episode's seed alone, so (parameters, seed) fixes
the episode; both rules draw the same stream, only the bound differs.

Pure numpy (no pydrake): the learner and the study use it to describe episodes too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Paper values (section 5.2): standard deviation of each offset, millimetres.
SIGMA_MM = 0.35
#: Per-axis bound of rule ``per_axis_mm``, millimetres (the paper's "+-0.49 mm" read per axis).
MAX_MM = 0.49
#: Bound of rule ``per_axis_sigma`` in standard deviations (the paper's "one standard deviation").
BOUND_SIGMA = 1.0
#: The truncation rules (docs/simulation.md, "The grasp perturbation").
RULES = ("per_axis_mm", "per_axis_sigma")
#: The rule of a study or an episode that names none: the paper's reading.
DEFAULT_RULE = "per_axis_sigma"


def truncation_mm(
    rule: str, sigma_mm: float, max_mm: float = MAX_MM, bound_sigma: float = BOUND_SIGMA
) -> float:
    """The per-axis bound of ``rule``, millimetres: ``max_mm`` or ``bound_sigma * sigma_mm``.

    Raises:
        ValueError: an unknown rule.
    """
    if rule == "per_axis_mm":
        return float(max_mm)
    if rule == "per_axis_sigma":
        return float(bound_sigma * sigma_mm)
    raise ValueError(f"perturbation rule must be one of {', '.join(RULES)}, got {rule!r}")


@dataclass(frozen=True)
class GraspPerturbation:
    """Offsets of the pipe in the gripper, millimetres, along the pipe's x_P and y_P axes.

    At the nominal grasp x_P is +x_H (world up) when the pipe is aligned with the bore, so
    ``dx_mm`` moves the pipe in the fitting's compliance direction and ``dy_mm`` sideways.
    """

    dx_mm: float = 0.0
    dy_mm: float = 0.0

    @property
    def radial_mm(self) -> float:
        """Distance of the pipe axis from its nominal position."""
        return math.hypot(self.dx_mm, self.dy_mm)

    def as_m(self) -> tuple[float, float]:
        """``(dx, dy)`` in metres (the values of the locked grasp-offset joints)."""
        return self.dx_mm * 1e-3, self.dy_mm * 1e-3


def truncated_normal(
    rng: np.random.Generator,
    sigma: float = SIGMA_MM,
    limit: float | None = None,
    size: int | tuple[int, ...] | None = None,
) -> float | np.ndarray:
    """Draws of N(0, sigma), each redrawn while its magnitude exceeds ``limit`` (rejection).

    Args:
        rng: the generator (its stream fixes the draws).
        sigma, limit: standard deviation and truncation, in the caller's unit; ``limit``
            ``None`` is the default rule's bound, ``BOUND_SIGMA`` x ``sigma``.
        size: ``None`` for one float, else the shape of the array returned. The draws are
            taken in array order and only the rejected entries are redrawn, so one draw of
            ``size=None`` consumes the stream as ``size=1`` does.

    Raises:
        ValueError: sigma or limit not positive (a non-positive limit would never accept).
    """
    if limit is None:
        limit = truncation_mm(DEFAULT_RULE, sigma)
    if not (sigma > 0 and limit > 0):
        raise ValueError(f"sigma and limit must be > 0, got sigma={sigma!r}, limit={limit!r}")
    out = rng.normal(0.0, sigma, size=1 if size is None else size)
    bad = np.abs(out) > limit
    while np.any(bad):
        out[bad] = rng.normal(0.0, sigma, size=int(bad.sum()))
        bad = np.abs(out) > limit
    return float(out[0]) if size is None else out


def sample_perturbation(
    seed: int, sigma_mm: float = SIGMA_MM, max_mm: float | None = None
) -> GraspPerturbation:
    """The grasp perturbation of the episode with this seed.

    Args:
        seed: non-negative integer; the same seed always gives the same perturbation.
        sigma_mm: standard deviation of each offset.
        max_mm: largest accepted magnitude of each offset (the bound of either rule,
            :func:`truncation_mm`); ``None`` is ``DEFAULT_RULE``'s, one ``sigma_mm``.

    Raises:
        ValueError: seed is not a non-negative integer.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    dx = truncated_normal(rng, sigma_mm, max_mm)
    dy = truncated_normal(rng, sigma_mm, max_mm)
    return GraspPerturbation(dx_mm=dx, dy_mm=dy)
