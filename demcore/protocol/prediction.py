"""The two-phase prediction of a case, its constants measured on the case's own packing
(docs/theory.md §2 and §5).

The two-phase model (:mod:`theory.superposition`) needs four things of a sample; each is
measured here on the DEM, none is assumed:

- K_c [-], the skeleton's k0 at cementation: sigma_x / sigma_z after step e (the
  preparation record);
- the split of the stresses at h (:func:`split_at_h`): what the cement holds of sigma_x and
  sigma_z, contact by contact (:func:`demcore.protocol.stresses.cement_release`);
- K0,NC [-], the virgin oedometric ratio of the skeleton without its cement, and K_el [-],
  its elastic ratio, both on the case's *untreated twin* (:func:`twin_params`: the same
  seed and preparation with p_c = 0 and the modulus E_cem throughout), loaded from P to
  (E_cem / E_end) P with the lateral faces fixed (:func:`virgin_line`). For linear contacts
  only P/E sets the state, so this loading sweeps the range of P/E the softening from E_cem
  to E_end at constant P sweeps in the dissolution, and its end has the debonded sample's
  P/E, where the unload-reload measures K_el.

One twin serves every case of a skeleton (the three k0_init, the stiffness models):
:data:`TWIN` is its stage, stored beside the preparation stages. :func:`predict` turns the
constants into the predictions the results file carries beside the DEM's k0(xi): the
attractor bracket k0_attr(K_el) to k0_attr(K0,NC), the end value with K_t = K_el and with
K_t = K0,NC, and the curve k0(xi) for both.
"""
from __future__ import annotations

import dataclasses
import time
from typing import NamedTuple

import numpy as np

from demcore.protocol import boundary, stresses
from demcore.protocol.params import CaseParams
from demcore.protocol.prepare import Sample
from theory.superposition import k0_attr, two_phase_k0_split

LOADING_STEPS = 4
"""Equal ratios in which the twin is loaded from P to (E_cem / E_end) P: each is one
equilibrium, so the ratio over the whole loading is that of a virgin line, not of a jump."""
RELOAD = 0.8
"""The unload-reload of K_el: sigma_z to RELOAD times its value and back, the lateral faces
fixed; K_el is the ratio of the reload (a fifth of the load: small enough to stay elastic,
large enough to lift the ratio above the servo's tolerance of 1 %)."""


def young_end(params: CaseParams) -> float:
    """E_end [Pa], the contact modulus once every bond is gone: E_u under the global and
    local models, E_cem under ``constant`` (its modulus never falls)."""
    return params.young_cemented if params.model == "constant" else params.young_untreated


def twin_params(params: CaseParams) -> CaseParams:
    """The untreated twin of a case: the same seed and preparation to step g without cement
    (p_c = 0) and at the modulus E_cem throughout (model ``constant``), with no theory and
    no probes of its own. The softening ratio E_cem / E_end is the case's
    (:func:`loading_ratio`)."""
    return dataclasses.replace(params, model="constant", p_c_override=0.0, theory="off",
                               probe_xi=())


def loading_ratio(params: CaseParams) -> float:
    """The twin's loading P -> ratio P [-]: E_cem / E_u, the factor by which the
    dissolution softens the contacts of a global or local case."""
    return params.young_cemented / params.young_untreated


def virgin_line(params: CaseParams, before: Sample) -> Sample:
    """The twin's stage, from its state after step g (on its virgin line, lateral faces
    fixed since step a): sigma_z from P to :func:`loading_ratio` P in :data:`LOADING_STEPS`
    equal ratios, then an unload-reload by :data:`RELOAD`. The record gains ``twin``:
    ``k0_nc`` = Delta sigma_x / Delta sigma_z [-] over the loading, ``k_el`` [-] of the
    reload, the stresses [Pa] at the start and at the end of the loading, the ratio, steps
    and wall time."""
    oedo, rng, record = before
    t0, step0 = time.perf_counter(), oedo.sim.step
    start = boundary.stresses(oedo.sim)
    ratio = loading_ratio(params)
    for factor in np.full(LOADING_STEPS, ratio ** (1.0 / LOADING_STEPS)):
        stresses.oedometric_ratio(oedo, factor)
    end = boundary.stresses(oedo.sim)
    stresses.oedometric_ratio(oedo, RELOAD)
    k_el, *_ = stresses.oedometric_ratio(oedo, 1.0 / RELOAD)
    twin = dict(k0_nc=(end[0] - start[0]) / (end[1] - start[1]), k_el=k_el, ratio=ratio,
                sigma_x_start=start[0], sigma_z_start=start[1], sigma_x_end=end[0],
                sigma_z_end=end[1], steps=oedo.sim.step - step0,
                wall_time=time.perf_counter() - t0)
    return Sample(oedo, rng, {**record, "twin": twin})


class Split(NamedTuple):
    """The stresses at h [Pa] (the faces'), and the part of each the cement holds: the
    contact-by-contact shares of :func:`~demcore.protocol.stresses.cement_release` in the
    Love-Weber sums, applied to the faces' stresses."""

    sigma_x: float
    sigma_z: float
    sigma_x_cement: float
    sigma_z_cement: float
    stiffness_ratio: float


def split_at_h(oedo, params: CaseParams) -> Split:
    """The :class:`Split` of the prepared sample ``oedo`` (after step h). The cement's
    share of the contact stiffness is w = (E_m - E_end)/E_m per contact; the stiffness
    ratio of the two phases is r = M_b / M_u = <E_m - E_end> / E_end over the real
    contacts (E_cem / E_u - 1 under the global model, 0 under ``constant``)."""
    sim, end = oedo.sim, young_end(params)
    young = oedo.moduli()[0]
    shares = stresses.cement_release(sim, young, end, params.mu)
    total, cement = stresses.love_stress(sim), stresses.love_stress(sim, *shares)
    sx, sz = boundary.stresses(sim)
    on = sim.pairs.active != 0
    r = float((young[on] - end).mean() / end) if on.any() else 0.0
    return Split(sx, sz, sx * cement[0, 0] / total[0, 0], sz * cement[2, 2] / total[2, 2], r)


def stiffness_lost(young_mean, xi, params: CaseParams):
    """The share of the bond phase's stiffness lost at each snapshot [-], the two-phase
    model's xi: 1 - (<E_m> - E_end) / (<E_m>_0 - E_end) from the DEM's mean contact modulus
    ``young_mean`` [Pa] (snapshot 0 first), which the global model lowers in step with the
    bonds broken and the local one with the areas dissolved; where the modulus does not
    fall (``constant``), the DEM's debonding factor ``xi`` [-] itself."""
    young_mean, end = np.asarray(young_mean, float), young_end(params)
    drop = young_mean[0] - end
    if not drop > 0.0:
        return np.clip(np.asarray(xi, float), 0.0, 1.0)
    return np.clip((young_mean[0] - young_mean) / drop, 0.0, 1.0)


def predict(params: CaseParams, split: Split, k_c: float, twin: dict, lost) -> dict:
    """The two-phase predictions of a case from its measured constants: ``k_c`` [-],
    ``split`` (:func:`split_at_h`), ``twin`` (the record of :func:`virgin_line`) and the
    share of the bond phase's stiffness ``lost`` [-] at each of the DEM's snapshots
    (:func:`stiffness_lost`). Returns {name: value}: the constants, the attractor
    k0_attr = K_c p + K_t (1 - p) (p = P_cem / P) with K_t = K_el and K0,NC, the end
    value (sigma^u_x + K_t sigma^b_z) / P for both, and the curves k0(xi) of
    :func:`theory.superposition.two_phase_k0_split` for both, shaped like ``lost``."""
    lost = np.asarray(lost, float)
    p = dict(p_cem=params.p_cementation, p_conf=params.pressure, k_c=k_c)
    out = dict(k_c=k_c, k0_nc=twin["k0_nc"], k_el=twin["k_el"], sigma_x_h=split.sigma_x,
               sigma_z_h=split.sigma_z, sigma_x_cement=split.sigma_x_cement,
               sigma_z_cement=split.sigma_z_cement, stiffness_ratio=split.stiffness_ratio)
    for tag, k_t in (("el", twin["k_el"]), ("nc", twin["k0_nc"])):
        def k0(at):
            return two_phase_k0_split(at, sigma_h=split.sigma_x, sigma_b_h=split.sigma_x_cement,
                                      sigma_b_v=split.sigma_z_cement, p_conf=params.pressure,
                                      k_t=k_t, k_el=twin["k_el"],
                                      stiffness_ratio=split.stiffness_ratio)
        out[f"attractor_{tag}"] = float(k0_attr(**p, k_t=k_t))
        out[f"final_{tag}"] = float(k0(1.0))
        out[f"curve_{tag}"] = k0(lost)
    return out
