"""The two-phase predictions in a case's results file (docs/theory.md §5): the constants
measured on the case's packing and its untreated twin, the attractor bracket and end
values as scalar variables, and the curves k0(xi) along ``step`` beside the DEM's, each with
CF units and a long name (:data:`PREDICTION`).

:func:`write_prediction` adds them to the results file with the attributes
``theory_status`` (``complete``) and ``theory_key`` (the digest of the parameters they were
made with), atomically.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from demcore.results.strength import write_dataset

_TWIN = "of the untreated twin (p_c = 0, E_cem throughout)"
_TO = "two-phase k0 of the fully debonded sample"
PREDICTION = {  # name: (the key of prediction.predict, units, long name)
    "theory_k_c": ("k_c", "1", "K_c, the skeleton's sigma_x / sigma_z at cementation "
                   "(after step e)"),
    "theory_k0_nc": ("k0_nc", "1", f"K0,NC, the virgin oedometric ratio d sigma_x / d sigma_z "
                     f"{_TWIN}, loaded from P to (E_cem / E_u) P"),
    "theory_k_el": ("k_el", "1", f"K_el, the elastic oedometric ratio of a reload {_TWIN} at "
                    "the end of its virgin loading"),
    "theory_sigma_x_h": ("sigma_x_h", "Pa", "sigma_x at h"),
    "theory_sigma_z_h": ("sigma_z_h", "Pa", "sigma_z at h"),
    "theory_sigma_x_cement": ("sigma_x_cement", "Pa", "the part of sigma_x at h the cement "
                              "holds (contact by contact, at frozen geometry)"),
    "theory_sigma_z_cement": ("sigma_z_cement", "Pa", "the part of sigma_z at h the cement "
                              "holds (contact by contact, at frozen geometry)"),
    "theory_stiffness_ratio": ("stiffness_ratio", "1", "r = M_b / M_u, the bond phase's "
                               "stiffness over the skeleton's at h"),
    "k0_attractor_el": ("attractor_el", "1", "attractor K_c p + K_t (1 - p), K_t = K_el"),
    "k0_attractor_nc": ("attractor_nc", "1", "attractor K_c p + K_t (1 - p), K_t = K0,NC"),
    "k0_theory_final_el": ("final_el", "1", f"{_TO}, (sigma^u_x + K_t sigma^b_z) / P, "
                           "K_t = K_el"),
    "k0_theory_final_nc": ("final_nc", "1", f"{_TO}, (sigma^u_x + K_t sigma^b_z) / P, "
                           "K_t = K0,NC"),
    "k0_theory_el": ("curve_el", "1", "two-phase k0 at the snapshot's loss of bond "
                     "stiffness, K_t = K_el"),
    "k0_theory_nc": ("curve_nc", "1", "two-phase k0 at the snapshot's loss of bond "
                     "stiffness, K_t = K0,NC"),
    "theory_wall_time": ("wall_time", "s", "wall time of the theory stage (with the twin's "
                         "loading where this case ran it)"),
}


def prediction_variables(made: dict) -> dict:
    """{name: (dims, value, attrs)} of :func:`demcore.protocol.prediction.predict`'s
    output: the curves along ``step``, the rest scalars."""
    out = {}
    for name, (key, units, long_name) in PREDICTION.items():
        value = np.asarray(made[key], float)
        out[name] = (("step",) if value.ndim else (), value,
                     {"units": units, "long_name": long_name})
    return out


def write_prediction(path, ds: xr.Dataset, made: dict, *, key: str, attrs: dict):
    """Rewrite the results file ``path`` (its Dataset ``ds``) with the predictions
    ``made``, ``theory_status`` complete, ``theory_key`` and ``attrs`` (netCDF-safe text: the
    twin's file), atomically; returns the new Dataset."""
    new = ds.assign(prediction_variables(made))
    new.attrs.update(attrs, theory_status="complete", theory_key=key)
    write_dataset(path, new)
    return new
