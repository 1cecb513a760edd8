"""Strength probes: a copy of the oedometer's state driven along a stress path to its limit
(docs/strength.md).

Compression is positive; strains are relative to the state the path branches from (the
branch), positive in compression; sigma_x is the lateral stress the oedometer measures,
sigma_z the vertical one. Between walls the faces are the walls maxX, maxY and maxZ (the
opposite walls stay), in a periodic cell the cell's faces (``protocol.boundary``):

- ``active``: sigma_z held at its branch value by the top servo, the lateral faces x and y
  moved outward at the constant strain rate eps' until sigma_x stops falling (it does not
  fall by more than ``tol_pressure`` sigma_z below its lowest value within
  ``probe_window`` of lateral strain: the peak), or the strain limit ``probe_strain`` is
  reached (no peak, an outcome), or, between walls, sigma_x reaches 0 (the rock stands
  unconfined: K_a = 0, an outcome). :math:`K_a = \\sigma_{x,min} / \\sigma_z`.
- ``passive``: the lateral faces pushed in until sigma_x stops rising:
  :math:`K_p = \\sigma_{x,max} / \\sigma_z`.
- ``triaxial``: sigma_x = sigma_y held at the branch's sigma_x by the lateral servos, z
  shortened at eps' to the strain limit: the deviator :math:`q = \\sigma_z - \\sigma_x`
  against the axial strain eps_a, with the volumetric strain eps_v; its peak and end.

The strain rate follows from the inertial number I (``probe_inertial``),

.. math:: \\dot\\varepsilon = \\frac{I}{d \\sqrt{\\rho / p}},\\qquad d = 2 R_{mean},\\quad
          p = (\\sigma_x + \\sigma_y + \\sigma_z) / 3

at the branch [1/s]. Each path's Mohr circle at failure, (sigma_1, sigma_3): active
(sigma_z, sigma_x,min), passive (sigma_x,max, sigma_z), triaxial (sigma_z, sigma_x) at the
peak of q. :func:`probe` runs the paths of one branch and fits the Mohr-Coulomb envelope
to their circles (:mod:`theory.envelope`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from demcore.engine.state import INTACT
from demcore.protocol import boundary
from demcore.protocol.events import PhaseBegan, Probed, emit
from demcore.protocol.oedometer import Oedometer
from demcore.protocol.params import CaseParams
from theory.envelope import fit_envelope, tangent_envelope

#: records of a path per probe_window of strain (the resolution of its peak's strain)
RECORDS_PER_WINDOW = 20
#: a held face's speed limit over the driven strain rate times its length [-]: the held
#: faces must outpace the elastic response to the driven ones (a Poisson-like ratio below 1
#: per driven face, two of them)
FOLLOW = 4.0
#: the least span of the circles' minor principal stresses over their mean,
#: (max - min) sigma_3 / |mean sigma_3| [-], for them to fix an envelope (:func:`probe_set`):
#: the envelope's intercept (its cohesion) and, where the strength is frictional, its slope
#: carry sqrt(2) |mean sigma_3| / span times the relative error of the circles' strengths,
#: at 0.3 at most 4.7 times: circles known to 2 % (a peak is resolved to tol_pressure
#: sigma_z, 1 % under the preset fast, on sigma_1 and on sigma_3; the seed scatter of K_p at
#: xi = 1 is 2 %, docs/strength.md) fix N to within 10 %, q_u to within 10 % of their sigma_1
SIGMA_3_SPREAD = 0.3


@dataclass
class PathResult:
    """One stress path from a branch: ``path`` (active, passive, triaxial); ``outcome``
    ('peak', 'no peak by eps = ...', 'unconfined'); ``ratio`` [-] K_a or K_p (the
    triaxial's peak sigma_z / sigma_x); ``sigma_1``, ``sigma_3`` [Pa] its Mohr circle at
    failure; ``strain_peak`` [-] the driven strain there (lateral for active and passive,
    axial for triaxial), ``eps_v_peak`` [-] the volumetric strain there; ``q_peak``,
    ``q_end`` [Pa] the deviator sigma_z - sigma_x at the peak and at the end; ``eps_v_end``
    [-]; ``steps`` and ``wall_time`` [s] of the path; ``rate`` [1/s] its strain rate;
    ``bonds_broken`` [-] during the path; the curves ``strain``, ``sigma_x``, ``sigma_y``,
    ``sigma_z`` [Pa] and ``eps_v`` at each record."""

    path: str
    outcome: str
    ratio: float
    sigma_1: float
    sigma_3: float
    strain_peak: float
    eps_v_peak: float
    q_peak: float
    q_end: float
    eps_v_end: float
    steps: int
    wall_time: float
    rate: float
    bonds_broken: int
    curves: dict = field(repr=False)


def strain_rate(params: CaseParams, sigma) -> float:
    """eps' = I / (d sqrt(rho / p)) [1/s] at the stresses ``sigma`` (3,) [Pa] (p their mean,
    at least tol_pressure P_confinement, so a stress-free branch still gets a rate)."""
    p = max(float(np.mean(sigma)), params.tol_pressure * params.pressure)
    return params.probe_inertial / (2.0 * params.r_mean * math.sqrt(params.density / p))


def _stresses(sim) -> np.ndarray:
    return np.array([boundary.stress(sim, a) for a in (boundary.X, boundary.Y, boundary.Z)])


def drive(oedo: Oedometer, path: str, confinement: float | None = None) -> PathResult:
    """Drive ``oedo`` (changed in place: give a copy) along ``path`` from where it stands
    (module docstring); returns the :class:`PathResult`. ``confinement`` [Pa]: the
    triaxial's sigma_x = sigma_y (default: the branch's sigma_x; another is reached by the
    lateral servos while z shortens)."""
    params, sim = oedo.params, oedo.sim
    t0, step0 = time.perf_counter(), sim.step
    bonds0 = sim.bonds.count(INTACT)
    sigma0 = _stresses(sim)
    rate = strain_rate(params, sigma0)
    box0 = boundary.extent(sim).copy()
    lateral = path in ("active", "passive")
    # a held face must follow the driven ones: its speed limit at least FOLLOW times the
    # driven strain rate over its length [m/s] (the oedometer's limits are set for a
    # sample at rest, and the lateral limit would cap the triaxial's lateral servos)
    oedo.min_vmax = FOLLOW * rate * box0
    if lateral:
        oedo.servo(boundary.Z, sigma0[boundary.Z])
        sign = 1.0 if path == "active" else -1.0  # the box lengthens along x and y
        for axis in (boundary.X, boundary.Y):
            boundary.set_rate(sim, axis, sign * rate)
    else:
        oedo.servo(boundary.Z, None)
        lateral_target = float(sigma0[boundary.X] if confinement is None else confinement)
        for axis in (boundary.X, boundary.Y):
            boundary.set_servo(sim, axis, lateral_target, vmax=0.0)
        oedo._set_vmax()
        boundary.set_rate(sim, boundary.Z, -rate)
    emit(PhaseBegan(f"probe {path}"))
    per_record = max(1, round(params.probe_window / RECORDS_PER_WINDOW / (rate * sim.dt)))
    tol = params.tol_pressure * sigma0[boundary.Z]
    curves = {name: [] for name in ("strain", "sigma_x", "sigma_y", "sigma_z", "eps_v")}
    best, best_at, outcome = None, 0, None
    while True:
        oedo.advance(per_record)
        box = boundary.extent(sim)
        strain = box / box0 - 1.0  # extension positive
        sig = _stresses(sim)
        driven = abs(strain[boundary.X]) if lateral else -strain[boundary.Z]
        curves["strain"].append(driven)
        curves["sigma_x"].append(sig[boundary.X])
        curves["sigma_y"].append(sig[boundary.Y])
        curves["sigma_z"].append(sig[boundary.Z])
        curves["eps_v"].append(1.0 - float(np.prod(box / box0)))
        k = len(curves["strain"]) - 1
        if path == "active":
            value = sig[boundary.X]
            if best is None or value < curves["sigma_x"][best] - tol:
                best = k
            if not boundary.periodic(sim) and value <= 0.0:
                best, outcome = k, "unconfined"
        elif path == "passive":
            value = sig[boundary.X]
            if best is None or value > curves["sigma_x"][best] + tol:
                best = k
        else:
            q = sig[boundary.Z] - sig[boundary.X]
            if best is None or q > curves["sigma_z"][best] - curves["sigma_x"][best]:
                best = k
        best_at = curves["strain"][best]
        if outcome:
            break
        if lateral and driven - best_at >= params.probe_window:
            outcome = "peak"
            break
        if driven >= params.probe_strain:
            outcome = ("peak" if path == "triaxial" and driven - best_at >= params.probe_window
                       else f"no peak by eps = {params.probe_strain:g}")
            break
    c = {name: np.array(values) for name, values in curves.items()}
    sx, sz = c["sigma_x"][best], c["sigma_z"][best]
    if outcome == "unconfined":
        sx = 0.0
    if path == "passive":
        s1, s3 = sx, sz
    else:
        s1, s3 = sz, sx
    return PathResult(
        path=path, outcome=outcome, ratio=sx / sz if path != "triaxial" else sz / sx,
        sigma_1=float(s1), sigma_3=float(s3), strain_peak=float(c["strain"][best]),
        eps_v_peak=float(c["eps_v"][best]), q_peak=float(sz - c["sigma_x"][best]),
        q_end=float(c["sigma_z"][-1] - c["sigma_x"][-1]), eps_v_end=float(c["eps_v"][-1]),
        steps=sim.step - step0, wall_time=time.perf_counter() - t0, rate=rate,
        bonds_broken=bonds0 - sim.bonds.count(INTACT), curves=c)


@dataclass
class ProbeSet:
    """The paths driven from one branch: ``paths`` {path: :class:`PathResult`} and the
    Mohr-Coulomb ``envelope`` of the circles of those that peaked
    (:class:`theory.envelope.MohrCoulombEnvelope`; two circles: their common tangent, more:
    the least-squares fit with its 95 % intervals; None with fewer than two, where their
    sigma_3 spread too little to fix one, or where they fix no real, positive friction
    angle: ``envelope_note`` says why, :func:`probe_set`)."""

    paths: dict
    envelope: object = None
    envelope_note: str = ""


def probe(oedo: Oedometer, xi: float = math.nan, confinement: float | None = None
          ) -> ProbeSet:
    """Drive a copy of ``oedo`` along each of its case's ``probe_paths``
    (:func:`drive`, the triaxial at ``confinement`` [Pa] if given; a
    :class:`~demcore.protocol.events.Probed` event for each, naming the branch's debonding
    factor ``xi``), then fit the envelope to the circles at failure (:func:`probe_set`)."""
    params = oedo.params
    arrays, meta = oedo.state()
    paths = {}
    for path in params.probe_paths:
        paths[path] = result = drive(Oedometer.restore(arrays, meta, params), path,
                                     confinement if path == "triaxial" else None)
        emit(Probed(xi, path, result.outcome, result.ratio, result.steps))
    return probe_set(paths)


def probe_set(paths: dict) -> ProbeSet:
    r"""The :class:`ProbeSet` of ``paths`` {path: :class:`PathResult`}: the Mohr-Coulomb
    envelope of the circles of the paths that failed ('peak' or 'unconfined'), or None and
    the note why.

    The criterion is a line in (sigma_3, sigma_1) [Pa],
    :math:`\sigma_1 = N \sigma_3 + q_u` with :math:`N = (1 + \sin\phi') / (1 - \sin\phi')`
    and the unconfined strength :math:`q_u = 2 c \sqrt{N}` (Labuz & Zang 2012). The circles
    fix its slope N over the span of their minor stresses,
    :math:`\Delta\sigma_3 = \max \sigma_3 - \min \sigma_3`, and its intercept q_u, at
    :math:`\sigma_3 = 0`, by extrapolating over the distance :math:`|\bar\sigma_3|` of
    their mean. With each circle's sigma_1 known to :math:`\delta\sigma_1` (an error of
    sigma_3 adds :math:`N \delta\sigma_3` to it),

    .. math:: \delta N \le \frac{\sqrt 2\, \delta\sigma_1}{\Delta\sigma_3}, \qquad
              \delta q_u = \sqrt{\frac{\delta\sigma_1^2}{n}
              + \bar\sigma_3^2\, \delta N^2}
              \approx \frac{\sqrt 2\, |\bar\sigma_3|}{\Delta\sigma_3}\, \delta\sigma_1

    (two circles: equalities; n circles: the least-squares slope's error
    :math:`\delta\sigma_1 / \sqrt{S_{33}}` is at most the bound, as
    :math:`S_{33} = \sum (\sigma_{3,i} - \bar\sigma_3)^2 \ge \Delta\sigma_3^2 / 2`).
    Where the strength is frictional, :math:`\bar\sigma_1 \approx N \bar\sigma_3`, the
    relative error :math:`\delta N / N` is the same factor times
    :math:`\delta\sigma_1 / \bar\sigma_1`. So circles with

    .. math:: \Delta\sigma_3 < S\, |\bar\sigma_3|, \qquad S = \mathtt{SIGMA\_3\_SPREAD}

    fix no envelope: their tangent's slope and cohesion are the scatter of their strengths
    (two circles of one sigma_3 touch each other there, and their common tangent is the line
    sigma = sigma_3, phi' = 90 deg, whatever their strengths). None as well with fewer than
    two circles, where they fix no real angle (one inside another), or where phi' <= 0.
    Two circles: their common tangent (:func:`theory.envelope.tangent_envelope`), more: the
    least-squares fit (:func:`theory.envelope.fit_envelope`)."""
    failed = [r for r in paths.values() if r.outcome in ("peak", "unconfined")]
    if len(failed) < 2:
        return ProbeSet(paths, None, f"{len(failed)} path(s) reached a peak: an envelope "
                                     "needs two circles")
    s1 = np.array([r.sigma_1 for r in failed])
    s3 = np.array([r.sigma_3 for r in failed])
    span, mean = float(np.ptp(s3)), float(np.mean(s3))
    if span < SIGMA_3_SPREAD * abs(mean):
        return ProbeSet(paths, None, f"the circles' sigma_3 span {span / 1e6:.3g} MPa, "
                                     f"{100 * span / abs(mean):.1f} % of their mean "
                                     f"{mean / 1e6:.3g} MPa (an envelope needs "
                                     f"{100 * SIGMA_3_SPREAD:.0f} %): they fix no envelope")
    try:
        envelope = (tangent_envelope(s1, s3) if len(failed) == 2 else fit_envelope(s1, s3))
    except ValueError as exc:  # the circles fix no real angle (one inside another)
        return ProbeSet(paths, None, str(exc))
    if envelope.phi <= 0.0:  # strength falling with pressure: no friction angle of a rock
        return ProbeSet(paths, None, f"the circles' common envelope falls with the pressure "
                                     f"(phi' = {math.degrees(envelope.phi):.1f} deg): they do "
                                     "not fix a friction angle")
    return ProbeSet(paths, envelope)
