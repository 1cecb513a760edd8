"""The stages of a case, declared once: what each runs, which parameters key it, its file.

A case is a pipeline (docs/model.md §5-§6)::

    stage        steps   keyed by the parameters acting in        file
    e            a-e     a, with E_cem and P_cementation           HEAD.after_e.npz
    g            f-g     a, f, g                                   HEAD.after_g.npz
    h            h       a, f, g, h                                HEAD.sample.npz
    dissolution  §6      the steps of the results (not the theory,  NAME.nc
                         the probes nor the run's threads)
    theory       theory  the dissolution's and ``theory``           NAME.nc (added to it)
    probes       probes  the dissolution's and the probes'         NAME.nc (added to it)

and beside them the untreated twin of a case's skeleton (:data:`TWIN`, keyed by the twin's
a-g and the softening ratio: HEAD.twin.npz), which the theory measures its constants on.

Each preparation stage stores its end state (with the random generator's), shared by every
case whose parameters agree with it on the stage's key: a study prepares each skeleton once,
and the three k0_init of a cementation and pressure share a-g. The dissolution writes the
case's results; the theory, asked for by ``theory = 'on'``, adds the two-phase model's
predictions from constants measured on the case's packing and its twin
(:mod:`demcore.protocol.prediction`); the strength probes, asked for by ``probe_xi``, branch
from its snapshots (:mod:`demcore.protocol.probes`) and add theirs to the same file. :data:`STAGES` is the one
table: the stage keys and file names below, the
search for the deepest stored stage and ``run_case(until=...)``
(:mod:`demcore.experiment`), the in-memory :func:`prepare`, the sweep's plan
(:mod:`demcore.study.sweep`) and ``debond run --prepare-only STAGE`` read it. A file's stem
is readable fields, then the first 8 hex digits of the SHA-1 of the stage's key (sorted
JSON): two cases that differ in any parameter of the key never share a file.
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from typing import Callable

from demcore.errors import ParameterError
from demcore.protocol.dissolve import Dissolution
from demcore.protocol.params import RESULT_STEPS, CaseParams
from demcore.protocol.prediction import predict, virgin_line
from demcore.protocol.prepare import Sample, confine, load_lateral, skeleton
from demcore.protocol.probes import probe


def digest(attrs: dict) -> str:
    """The first 8 hex digits of the SHA-1 of ``attrs`` as sorted JSON."""
    return hashlib.sha1(json.dumps(attrs, sort_keys=True, default=str).encode()).hexdigest()[:8]


@dataclass(frozen=True)
class Stage:
    """One row of the pipeline: its ``name``; the procedure's ``steps`` it runs; ``acts``,
    the steps (:data:`demcore.protocol.params.STEPS`) whose parameters key it, with
    ``derived``, the derived values (properties of CaseParams) through which others act
    before their own step; its file's ``suffix`` and readable ``head``; ``run``, the
    function that runs it: a preparation stage ``run(params, before) -> Sample`` from the
    :class:`~demcore.protocol.prepare.Sample` the stage before left (None for the first),
    the dissolution ``run(dissolution, oedo)``, the increments' snapshots one by one
    (:meth:`demcore.protocol.dissolve.Dissolution.run`), the theory
    ``run(params, split, k_c, twin, xi)`` (:func:`demcore.protocol.prediction.predict`),
    the probes ``run(oedo)`` from one branch state (:func:`demcore.protocol.probes.probe`);
    ``stored``: the stage's end state is stored and shared (a preparation stage), else it
    writes the case's results; ``into``: the stage whose file this one adds to (its own
    name then names no file), ``mark`` the prefix of the attributes that say how far it got
    there (``MARK_status``, ``MARK_key``); ``asked(params)``: whether a case runs the stage
    (the theory only with ``theory = 'on'``, the probes only with ``probe_xi``)."""

    name: str
    steps: str
    acts: tuple
    suffix: str
    head: Callable[[CaseParams], str]
    run: Callable
    derived: tuple = ()
    stored: bool = True
    into: "Stage | None" = None
    mark: str = ""
    asked: Callable[[CaseParams], bool] = lambda params: True

    def key(self, params: CaseParams) -> dict:
        """The values that determine the stage's outcome: every parameter acting in its
        steps, and its derived values. Cases with the same key share the stage's file."""
        return {**params.acting(self.acts),
                **{name: getattr(params, name) for name in self.derived}}

    def stem(self, params: CaseParams) -> str:
        """The file stem: the readable head, then the digest of :meth:`key`."""
        return f"{self.head(params)}_{digest(self.key(params))}"

    def file(self, params: CaseParams) -> str:
        """The stage's file name in the output folder."""
        if self.into is not None:
            return self.into.file(params)
        return self.stem(params) + self.suffix

    def first_difference(self, params: CaseParams, attrs: dict, allowed=()):
        """The first parameter of the stage's key in which the stored parameters ``attrs``
        (``to_attrs`` of the case a state was made for) differ from ``params``, as
        ``(name, theirs, ours)``; None if they agree. ``allowed`` may differ. A parameter
        the stored ones lack takes the value such files meant
        (:meth:`CaseParams.with_older`)."""
        attrs = CaseParams.with_older(attrs)
        for name, value in params.acting(self.acts).items():
            if name not in allowed and attrs.get(name) != value:
                return name, attrs.get(name), value
        return None

    def done(self, params: CaseParams, attrs: dict) -> bool:
        """Whether the results file's attributes ``attrs`` hold this stage, added to it
        with the case's parameters (``MARK_status`` complete, ``MARK_key`` the digest of
        :meth:`key`); a stage the case does not ask for is done."""
        return not self.asked(params) or (
            attrs.get(f"{self.mark}_status") == "complete"
            and attrs.get(f"{self.mark}_key") == digest(self.key(params)))


def _n_s(params):
    return f"N{params.grains}_s{params.seed}"


_DISSOLUTION = Stage(
    "dissolution", "§6", RESULT_STEPS, ".nc",
    lambda p: (f"{p.cementation}_P{p.pressure:g}_k{p.k0_init:g}_{p.model}_{_n_s(p)}_"
               f"{p.preset}"), Dissolution.run, stored=False)

STAGES = (
    Stage("e", "a-e", ("a",), ".after_e.npz",
          lambda p: f"E{p.young_cemented:g}_Pc{p.p_cementation:g}_{_n_s(p)}", skeleton,
          derived=("young_cemented", "p_cementation")),
    Stage("g", "f-g", ("a", "f", "g"), ".after_g.npz",
          lambda p: f"{p.cementation}_P{p.pressure:g}_{p.model}_{_n_s(p)}", confine),
    Stage("h", "h", ("a", "f", "g", "h"), ".sample.npz",
          lambda p: f"{p.cementation}_P{p.pressure:g}_k{p.k0_init:g}_{_n_s(p)}", load_lateral),
    _DISSOLUTION,
    Stage("theory", "theory", RESULT_STEPS + ("theory",), ".nc", _DISSOLUTION.head, predict,
          stored=False, into=_DISSOLUTION, mark="theory", asked=lambda p: p.theory == "on"),
    Stage("probes", "probes", RESULT_STEPS + ("probe",), ".nc", _DISSOLUTION.head, probe,
          stored=False, into=_DISSOLUTION, mark="probe", asked=lambda p: bool(p.probe_xi)),
)
"""The pipeline of a case, in the order its stages run."""

TWIN = Stage("twin", "twin", ("a", "f", "g"), ".twin.npz",
             lambda p: f"twin_{p.cementation}_P{p.pressure:g}_{_n_s(p)}", virgin_line,
             derived=("young_cemented",))
"""The untreated twin's virgin loading (:func:`demcore.protocol.prediction.virgin_line`),
run on the twin's parameters (:func:`demcore.protocol.prediction.twin_params`) from its
stored stage g and stored itself: one per skeleton and softening ratio, shared by every
case of it that asks for the theory."""

STAGE = {stage.name: stage for stage in STAGES}
PREPARATION = tuple(stage for stage in STAGES if stage.stored)
"""The stages whose end state is stored: the skeleton (e), the confined sample (g), the
prepared sample (h)."""
SAMPLE = STAGE["h"]
"""The last preparation stage: its file is the prepared sample (``--from-sample``)."""
DISSOLUTION = STAGE["dissolution"]
THEORY = STAGE["theory"]
PROBES = STAGE["probes"]
ADDED = tuple(stage for stage in STAGES if stage.into is DISSOLUTION)
"""The stages that add to the results file of the dissolution: the theory, the probes."""


def asked(params: CaseParams) -> tuple:
    """The stages the case ``params`` runs, in order (the theory only with ``theory =
    'on'``, the probes only with ``probe_xi``)."""
    return tuple(stage for stage in STAGES if stage.asked(params))


def stage(name: str) -> Stage:
    """The stage called ``name``; a ParameterError names the stages there are."""
    if name not in STAGE:
        raise ParameterError(f"stage = {name!r}: expected one of {list(STAGE)}")
    return STAGE[name]


def added_upto(name: str | None = None) -> tuple:
    """The stages of :data:`ADDED` up to ``name``, included: all of them for None, none for
    a preparation stage or the dissolution."""
    if name is None:
        return ADDED
    return ADDED[:ADDED.index(stage(name)) + 1] if stage(name) in ADDED else ()


def upto(name: str) -> tuple:
    """The stages of the pipeline from the first to ``name``, included."""
    return STAGES[:STAGES.index(stage(name)) + 1]


def case_name(params: CaseParams) -> str:
    """The file stem of a case's results, lock, checkpoint and final state (``NAME.nc``,
    ``NAME.lock``, ``NAME.checkpoint.npz``, ``NAME.final.npz``)."""
    return DISSOLUTION.stem(params)


def sample_name(params: CaseParams, name: str = "h") -> str:
    """The file stem of the stored state after preparation stage ``name``."""
    return stage(name).stem(params)


def sample_file(params: CaseParams, name: str = "h") -> str:
    """The file name of the stored state after preparation stage ``name``."""
    return stage(name).file(params)


def prepare(params: CaseParams, until: str = "h") -> Sample:
    """The preparation in memory, stage after stage to ``until`` (one of
    :data:`PREPARATION`), nothing stored: the :class:`~demcore.protocol.prepare.Sample`
    after it, its record's ``wall_time`` [s] the whole preparation's. ``until='g'`` stops
    after the confinement: the sample then lies on its virgin oedometric line (lateral
    walls fixed since step a), as a probe of the skeleton needs it."""
    if until not in (s.name for s in PREPARATION):
        raise ParameterError(f"until = {until!r}: give one of "
                             f"{[s.name for s in PREPARATION]}")
    t0, sample = time.perf_counter(), None
    for each in upto(until):
        sample = each.run(params, sample)
    sample.record["wall_time"] = time.perf_counter() - t0
    return sample
