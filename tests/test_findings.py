"""Tests of reports.findings: each verdict on synthetic runs built to satisfy or break it."""
import numpy as np
import xarray as xr

from demcore.protocol.params import CEMENTATIONS
from demcore.results.store import BASE
from reports.cases import Run
from reports.findings import NOT_IN_STUDY, findings_table


def run(cementation="13MB", pressure=1e6, k0_init=0.7, model="global", variant=BASE,
        k0=(0.7, 0.4), coordination=(5.0, 5.5), surface=1e-9, p_c=1.0, made=100, left=90):
    n = len(k0)
    data = xr.Dataset(
        {"k0": ("step", np.asarray(k0, float)),
         "coordination": ("step", np.linspace(*coordination, n)),
         "dissolved_surface": ("step", np.linspace(0.0, surface, n)),
         "status": ((), "complete"), "p_c": ((), p_c),
         "prep_n_bond_cementation": ((), made), "prep_n_bond_after_h": ((), left)})
    coords = dict(cementation=cementation, pressure=pressure, k0_init=k0_init, model=model,
                  seed=0, variant=variant)
    return Run(coords, data)


def test_window_counts_every_global_case():
    rows = findings_table([run(k0=(0.7, 0.40)), run(k0_init=0.2, k0=(0.2, 0.30))]).rows
    assert rows[0][2] == "yes" and rows[0][1].startswith("2 of 2")
    rows = findings_table([run(k0=(0.7, 0.40)), run(k0_init=0.2, k0=(0.2, 0.22))]).rows
    assert rows[0][2].startswith("no") and "0.220" in rows[0][1]


def test_constant_modulus_two_mechanisms():
    ok = [run(model="constant", k0_init=0.2, k0=(0.2, 0.3)),
          run(model="constant", k0_init=0.7, k0=(0.7, 0.72))]
    assert findings_table(ok).rows[1][2].startswith("yes")
    flat = [run(model="constant", k0_init=0.2, k0=(0.2, 0.22)), ok[1]]
    assert findings_table(flat).rows[1][2].startswith("no")
    assert findings_table(ok[:1]).rows[1][2] == NOT_IN_STUDY


def test_p_c_light_preparation_coordination_duration():
    p_c = [run("11BB", 1e5, 0.2, p_c=0.98, k0=(0.2, 0.39)),
           run("11BB", 1e5, 0.2, variant="p_c_override=0.5", p_c=0.5, k0=(0.2, 0.41))]
    light = [run("2T", k0=(0.7, 0.45)), run("13MB", k0=(0.7, 0.40))]
    loss = [run("2T", 1e7, 0.2, k0=(0.2, 0.3), made=100, left=10)]
    rising = [run(pressure=p, coordination=(c, c + 0.5)) for p, c in ((1e5, 4.5), (1e7, 6.0))]
    slow = [run(c, surface=CEMENTATIONS[c].young * 1e-18) for c in ("2T", "11BB", "13MB")]
    rows = findings_table(p_c + light + loss + rising + slow).rows
    assert [r[2].split()[0] for r in rows[2:]] == ["yes"] * 5, rows
    swapped = [run(c, surface=s) for c, s in zip(list(CEMENTATIONS)[1:], (1, 2, 3, 5, 4))]
    assert findings_table(swapped).rows[6][2].startswith("yes")  # rank correlation 0.9
    fast = [run(c, surface=1e-3 / CEMENTATIONS[c].young) for c in ("2T", "11BB", "13MB")]
    assert findings_table(fast).rows[6][2].startswith("no")
    assert findings_table([run("2T", 1e7, 0.2, made=100, left=80)]).rows[4][2].startswith("no")


def test_preparation_loss_read_from_an_out_of_reach_stop():
    """A light case whose step h stopped (k0_init out of reach: a physical outcome recorded
    with its numbers in sweep_status.json) counts with the bonds its fields name."""
    entry = {"state": "stopped", "stopped": "k0_init out of reach", "variant": "base",
             "cementation": "2T", "pressure": 1e7, "k0_init": 0.2, "model": "global",
             "fields": {"phase": "h", "n_bond_intact": 12, "n_bond_f": 400}}
    rows = findings_table([], {"2T_P1e+07_k0.2_global_N200_s0_fast_x": entry}).rows
    assert "97 %" in rows[4][1] and rows[4][2].startswith("yes")
    other = dict(entry, pressure=1e6)
    assert findings_table([], {"x": other}).rows[4][2] == NOT_IN_STUDY
