"""Tests of reports: the report of a small synthetic sweep has every figure, non-empty (200 dpi
PNG and PDF), linked from report.html with its caption; a figure without cases is not drawn
and its caption says why; legends name only the fields in which the runs differ."""
import csv
import json
import re

import matplotlib.image as mpimg
from PIL import Image

from debond import cli
from demcore.protocol.params import make_case
from reports.report import FIGURES, build_report
from synthetic import write_case


def small_sweep(directory):
    """10 synthetic cases: 2 cementations x 2 k0_init x 2 models at 1 MPa, one running case
    at 0.1 MPa, one p_c variant; a status file with one failed case."""
    for cementation in ("2T", "13MB"):
        for k0_init in (0.2, 0.7):
            for model in ("global", "constant"):
                write_case(directory, make_case(cementation, 1e6, k0_init, grains=150,
                                                model=model), steps=6)
    write_case(directory, make_case("13MB", 1e5, 0.2, grains=150), steps=4, status="running")
    write_case(directory, make_case("11BB", 1e5, 0.2, grains=150, p_c_override=0.5), steps=3)
    (directory / "sweep_status.json").write_text(json.dumps(
        {"cases": {"2T_P1e+07_bad": {"state": "failed", "error": "RuntimeError: synthetic"}}}))


def check_figures(html_path):
    """Every figure of FIGURES is in the page: drawn, with a caption and non-empty 200 dpi
    PNG and PDF files that the page links, or not drawn, its caption in its place and no
    file; returns the page."""
    out, page = html_path.parent, html_path.read_text()
    names = re.findall(r'<figure id="([^"]+)"', page)
    missing = re.findall(r'<p id="([^"]+)" class="missing">', page)
    assert len(names) + len(missing) == len(FIGURES) == len(set(names + missing))
    for name in names:
        for ext in ("png", "pdf"):
            assert (out / f"{name}.{ext}").stat().st_size > 0, name
            assert f'href="{name}.{ext}"' in page, name
        assert f'src="{name}.png"' in page and (out / f"{name}.pdf").read_bytes()[:4] == b"%PDF"
        image = mpimg.imread(out / f"{name}.png")
        assert (image != image[0, 0]).any(), name  # more than one colour
        with Image.open(out / f"{name}.png") as png:
            assert [round(d) for d in png.info["dpi"]] == [200, 200], name
            assert png.size[0] <= 7.3 * 200, name  # at most the page width
    for name in missing:
        assert not list(out.glob(f"{name}.*")), name
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", page, re.S)
    assert len(captions) == len(names) and all(len(c) > 100 for c in captions)
    return page


def test_report_of_a_small_sweep_has_every_figure(tmp_path):
    small_sweep(tmp_path)
    page = check_figures(build_report(tmp_path))
    # every figure has cases to draw in this sweep but k0_size, which needs several N, the
    # two of the strength probes and the two of the theory, which no case of it ran
    assert page.count("Not drawn") == 5
    assert "Not drawn: the study has no case run at more than one grain count N" in page
    assert "Not drawn: the study has no case with strength probes (probe_xi)" in page
    assert "Not drawn: the study has no case with strength probes and an envelope" in page
    assert page.count("Not drawn: the study has no case run with theory = &quot;on&quot; (no "
                      "case set it)") == 2
    # the theory section stands, its tables empty, saying that theory = "on" was not set
    assert '<h2 id="theory-section">' in page
    assert page.count("no case of the study ran with theory = &quot;on&quot;") == 3
    assert "Cases: 10 cases" in page  # rupture modes: every case
    assert "Cases: 9 cases" in page  # delta k0: the main grid's cases
    assert "5 of 5 cases lie inside the window. Cases: 5 cases" in page  # k0(xi): global
    assert "RuntimeError: synthetic" in page
    assert ("<b>sweep</b>: 1 cases: 0 complete, 0 stopped (a physical outcome), 1 failed, 0 not "
            "run to the end</li>") in page  # the status file's one case: over, not partial
    report = tmp_path / "report"
    for table in ("findings", "preparation_bonds", "failure", "fault", "theory",
                  "theory_summary"):
        assert f'<table id="{table}">' in page and (report / f"{table}.csv").stat().st_size > 0
    rows = (report / "preparation_bonds.csv").read_text().splitlines()
    assert len(rows) == 1 + 10 and rows[1].endswith(",400,390,380,20,5.0")
    # the failure table's 'k0 end' of the case not run to its end is its last state: it says
    # so, and that its run is gone (status running, no live lock)
    interrupted = "interrupted (4 snapshots saved; run the same command to resume)"
    with open(report / "failure.csv", newline="") as f:
        failure = list(csv.DictReader(f))
    assert sorted(row["status"] for row in failure) == ["complete"] * 9 + [interrupted]
    assert f"<td>{interrupted}</td><td>4</td>" in page  # the case list
    assert page.count("<tr><td>") >= 4 * 10 + 7  # four tables and the case list
    # the fault table: no case has probes, the fault and the assumed-phi parts stand
    with open(report / "fault.csv", newline="") as f:
        fault = list(csv.DictReader(f))
    assert len(fault) == 10 and {row["(a) rock: k0 meets"] for row in fault} == {"no probes"}
    assert all(row["(b) critical plane: largest T_s (xi)"][0].isdigit() for row in fault)


def test_report_of_a_probed_sweep_answers_the_fault_question(tmp_path):
    """Four cases probed at xi 0, 0.5, 1 (two cementations, seeds 0 and 1) and one without
    probes: the fault table answers (a) for the probed ones and reads 'no probes' for the
    other, both figures of the probes are drawn, the probes' variables carry their units."""
    import xarray as xr

    for cementation in ("2T", "13MB"):
        for seed in (0, 1):
            write_case(tmp_path, make_case(cementation, 1e6, 0.7, grains=150, seed=seed,
                                           probe_xi=(0, 0.5, 1)), steps=11)
    bare = write_case(tmp_path, make_case("2MB", 1e6, 0.7, grains=150), steps=6)
    ds = xr.load_dataset(next(p for p in tmp_path.glob("2T*.nc")))
    assert {ds[n].attrs["units"] for n in ("K_a", "K_p", "probe_branch_xi")} == {"1"}
    assert ds["friction_angle"].attrs["units"] == "degree"
    assert ds["cohesion"].attrs["units"] == "Pa" and ds.sizes["probe_xi"] == 3
    page = check_figures(build_report(tmp_path))
    for name in ("k0_window", "strength_xi"):
        assert f'<figure id="{name}">' in page
    assert '<table id="fault">' in page and "The fault answer of every case" in page
    with open(tmp_path / "report" / "fault.csv", newline="") as f:
        rows = {row["case"]: row for row in csv.DictReader(f)}
    assert len(rows) == 5
    unprobed = [row for name, row in rows.items() if name.startswith("2MB")]
    assert [row["(a) rock: k0 meets"] for row in unprobed] == ["no probes"]
    # its fault part stands without probes: k0 falls from 0.7 to about 0.35, above the 0.32
    # at which a critical plane of friction 0.6 slips, and below tan^2(45 - 10) = 0.49 of
    # the assumed phi = atan(mu) = 20 deg
    assert unprobed[0]["(b) critical plane: T_s reaches 0.6 at xi"] == "never"
    assert unprobed[0]["(b) critical plane: largest T_s (xi)"].endswith("(xi 1.000)")
    assert 0.3 < float(unprobed[0]["(c) assumed phi = 20.0 deg, c = 0: first failure xi"]) < 1
    probed = [row for name, row in rows.items() if not name.startswith("2MB")]
    # the synthetic k0 ends near 0.35-0.4, above K_a (<= 0.22): never, with its margin
    assert {row["(a) rock: k0 meets"] for row in probed} == {"never"}
    assert all(row["probed xi (branch)"] == "0.000-1.000 (3 probes)" for row in probed)
    assert all("(K_a, xi " in row["(a) smallest margin (limit, xi)"] for row in probed)
    assert bare.exists()


def test_report_with_missing_cases_says_what_it_could_not_draw(tmp_path, capsys):
    write_case(tmp_path, make_case("2MB", 1e7, 1.5, grains=150, model="constant"), steps=1,
               status="running")
    out = tmp_path / "elsewhere"
    assert cli.main(["report", str(tmp_path), "--out", str(out), "--phi", "30"]) == 0
    assert "report.html" in capsys.readouterr().out
    page = check_figures(out / "report.html")
    assert page.count("Not drawn: the study has no case of the main grid with the global") == 6
    assert "Not drawn: the study has no variant" in page
    assert "phi = 30.0 deg" in page
    assert "Failed cases" not in page and "<b>sweep</b>" not in page  # no status file


def test_report_of_a_sweep_not_over_says_it_is_partial(tmp_path):
    """The status file plans three cases, one ran: the report counts the sweep's cases, not
    only the results files it found, and says that it is partial."""
    write_case(tmp_path, make_case("2T", 1e6, 0.7, grains=150), steps=3)
    (tmp_path / "sweep_status.json").write_text(json.dumps({"cases": {
        "a": {"state": "complete"}, "b": {"state": "pending"}, "c": {"state": "running"}}}))
    page = build_report(tmp_path).read_text()
    assert ("3 cases: 1 complete, 0 stopped (a physical outcome), 0 failed, 2 not run to the "
            "end (the sweep is not over: this report is partial)") in page


def test_legend_names_only_the_fields_in_which_runs_differ(tmp_path):
    """Three runs of one case at N 60 and 200, seeds 0 and 3: the legend names N and seed,
    the title what they share, the boundary included; a single run's label names every
    field but the defaults; a
    report figure that styles runs by cementation and k0_init says they share a style."""
    from reports.cases import hidden, legend_labels
    from reports.plot import read_run

    paths = [write_case(tmp_path, make_case("13MB", 1e6, 0.7, grains=n, seed=seed))
             for n, seed in ((60, 0), (200, 0), (200, 3))]
    runs = [read_run(p) for p in paths]
    labels, common = legend_labels(runs)
    assert labels == ["N 60, seed 0", "N 200, seed 0", "N 200, seed 3"]
    assert common == "13MB, 1 MPa, $k_{0,\\mathrm{init}}$ 0.7, global, walls"
    assert legend_labels(runs[:1]) == (["13MB, 1 MPa, $k_{0,\\mathrm{init}}$ 0.7, global, "
                                        "walls, N 60"], "")
    assert hidden(runs) == "N 60, 200; seed 0, 3" and hidden(runs[1:2]) == ""


def test_a_legend_and_the_case_list_name_the_boundary(tmp_path):
    """A case between walls and the same case in a periodic cell: the legend tells them
    apart by their boundary, not as two unnamed curves."""
    from reports.cases import legend_labels
    from reports.plot import read_run

    runs = []
    for boundary in ("walls", "periodic"):
        (tmp_path / boundary).mkdir()
        runs.append(read_run(write_case(tmp_path / boundary,
                                        make_case("13MB", 1e6, 0.7, grains=200,
                                                  boundary=boundary))))
    labels, common = legend_labels(runs)
    assert labels == ["walls", "periodic cell"] and "N 200" in common
