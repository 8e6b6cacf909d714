"""scripts/figures.py: the figures the docs quote are marked with the metric and run they come from
(docs/metrics.md, "Figures in the docs"); check and update on synthetic runs, no flow run needed."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from qaccel.report.metrics import METRICS

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "figures.py"

_spec = importlib.util.spec_from_file_location("figures", SCRIPT)
figures = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(figures)


def _current(name):
    """``name``, or its new name once its prefix is renamed (qaccel.report.metrics.RENAMED_PREFIXES)."""
    from qaccel.report import metrics
    for old, new in getattr(metrics, "RENAMED_PREFIXES", {}).items():
        if name.startswith(old) and name not in METRICS:
            return new + name[len(old):]
    return name


def _run(*args, cwd):
    p = subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def _docs_figures():
    return [f for d in figures.default_docs() for f in figures.parse_figures(d)]


# (a) the markers of the docs


def test_every_marker_in_the_docs_parses_and_names_a_metric():
    figs = _docs_figures()
    assert figs, "no marked figure in README.md or docs/*.md"
    for f in figs:
        assert f.metric in METRICS, f"{f.where()}: {f.metric}"
    raw = sum(p.read_text().count("<!-- fig:") for p in figures.default_docs())
    examples = 1    # docs/metrics.md's example, in inline code
    assert len(figs) == raw - examples


def test_the_flow_figures_the_readme_must_tie_are_marked():
    marked = {f.metric for f in figures.parse_figures(ROOT / "README.md") if f.label == "flow"}
    want = {"design__instance__area", "qaccel__fmax__mhz", "qaccel__steps_per_second", "synth__flip_flop__count",
            "fpga__ice40_up5k__fmax__mhz", "qaccel__learn__instance__area", "qaccel__learn__fmax__mhz",
            "qaccel__learn__updates_per_cycle", "qaccel__learn__updates_per_second",
            "qaccel__eight__fmax__mhz", "qaccel__eight__updates_per_cycle", "qaccel__eight__updates_per_second"}
    assert {_current(n) for n in want} <= marked


def test_the_readme_quotes_each_metric_consistently(tmp_path):
    """A run holding, for each marked metric, its most precise printed value agrees with every mark:
    two quotes of one metric may differ only in precision."""
    runs = {}
    for f in _docs_figures():
        value = float(f.text.replace(",", "")) / f.factor
        decimals = len(f.text.split(".")[1]) if "." in f.text else 0
        have = runs.setdefault(f.label, {}).get(f.metric)
        if have is None or decimals > have[1]:
            runs[f.label][f.metric] = (value, decimals)
    args = []
    for label, values in runs.items():
        (tmp_path / label).mkdir()
        (tmp_path / label / "metrics.json").write_text(json.dumps({k: v for k, (v, _) in values.items()}))
        args.append(f"{label}={tmp_path / label}")
    status, out = _run("check", *args, cwd=tmp_path)
    assert status == 0, out


# (b) check and update on a small markdown

DOC = """# Results

The top: 52,115 um²<!-- fig: run design__instance__area --> at **203.0 MHz**<!-- fig: run qaccel__fmax__mhz -->.
| learner | 0.856 mm²<!-- fig: run qaccel__learn__instance__area *1e-6 --> | 0.99928<!-- fig: run qaccel__learn__updates_per_cycle --> |
Utilisation 65.9%<!-- fig: run design__instance__utilization % -->, 54.5 M<!-- fig: run qaccel__learn__updates_per_second *1e-6 --> updates/s.
An example, not a figure: `1.0 MHz<!-- fig: run qaccel__fmax__mhz -->`.
"""

METRICS_OK = {"design__instance__area": 52115.04, "qaccel__fmax__mhz": 202.963,
              "qaccel__learn__instance__area": 855724.2, "qaccel__learn__updates_per_cycle": 0.999282, "design__instance__utilization": 0.6589,
              "qaccel__learn__updates_per_second": 54.46e6, "units": {}}


@pytest.fixture
def case(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text(DOC)
    run = tmp_path / "run"
    run.mkdir()

    def metrics(**changes):
        (run / "metrics.json").write_text(json.dumps({**METRICS_OK, **changes}))
    metrics()
    return tmp_path, doc, metrics


def test_check_passes_when_the_figures_agree(case):
    tmp, doc, _ = case
    status, out = _run("check", "--doc", doc, f"run={tmp / 'run'}", cwd=tmp)
    assert status == 0, out
    assert "6 figures" in out


def test_check_names_the_line_of_a_figure_that_differs_and_update_fixes_it(case):
    tmp, doc, metrics = case
    metrics(qaccel__fmax__mhz=210.04, design__instance__area=1234567.8)
    status, out = _run("check", "--doc", doc, f"run={tmp / 'run'}", cwd=tmp)
    assert status == 1
    assert "doc.md:3: 203.0 differs" in out and "doc.md:3: 52,115 differs" in out
    assert out.count("differs") == 2
    assert doc.read_text() == DOC    # check writes nothing
    status, out = _run("update", "--doc", doc, f"run={tmp / 'run'}", cwd=tmp)
    assert status == 0, out
    assert doc.read_text() == DOC.replace("52,115 um²", "1,234,568 um²").replace("**203.0 MHz**", "**210.0 MHz**")
    assert _run("check", "--doc", doc, f"run={tmp / 'run'}", cwd=tmp)[0] == 0


def test_update_keeps_the_printed_precision_of_scaled_figures(case):
    tmp, doc, metrics = case
    metrics(qaccel__learn__instance__area=901234.0, qaccel__learn__updates_per_cycle=0.9651234,
            design__instance__utilization=0.7012, qaccel__learn__updates_per_second=272.84e6)
    assert _run("update", "--doc", doc, f"run={tmp / 'run'}", cwd=tmp)[0] == 0
    text = doc.read_text()
    for printed in ("0.901 mm²", "0.96512<!--", "70.1%", "272.8 M<!--"):
        assert printed in text


def test_a_metric_missing_from_the_run_fails_the_check(case):
    tmp, doc, metrics = case
    metrics(qaccel__fmax__mhz=None)
    status, out = _run("check", "--doc", doc, f"run={tmp / 'run'}", cwd=tmp)
    assert status == 1 and "doc.md:3: 203.0: qaccel__fmax__mhz is null in run run" in out
    data = {k: v for k, v in METRICS_OK.items() if k != "design__instance__utilization"}
    (tmp / "run" / "metrics.json").write_text(json.dumps(data))
    status, out = _run("check", "--doc", doc, f"run={tmp / 'run'}", cwd=tmp)
    assert status == 1 and "doc.md:5: 65.9: design__instance__utilization is missing from run run" in out


@pytest.mark.parametrize("edit, args, message", [
    (None, ["other={run}"], "doc.md:3: unknown label run"),
    (("qaccel__fmax__mhz -->.", "qaccel__fmax__ghz -->."), ["run={run}"],
     "doc.md:3: qaccel__fmax__ghz is not a metric"),
    (("--> updates/s", "*x -->"), ["run={run}"], "doc.md:5:"),
    (None, ["run={tmp}"], "no metrics.json"),
])
def test_bad_input_exits_2_naming_the_file_and_line(case, edit, args, message):
    tmp, doc, _ = case
    if edit:
        doc.write_text(DOC.replace(*edit))
    args = [a.format(run=tmp / "run", tmp=tmp) for a in args]
    status, out = _run("check", "--doc", doc, *args, cwd=tmp)
    assert status == 2 and message in out, out


def test_a_renamed_metric_name_is_refused_with_its_new_name(case, monkeypatch):
    monkeypatch.setattr(figures.metrics_module, "RENAMED_PREFIXES", {"qaccel__old__": "qaccel__new__"})
    with pytest.raises(figures.BadInput, match=r"doc.md:1: qaccel__old__fmax__mhz .*renamed: qaccel__new__fmax__mhz"):
        figures._check_name("qaccel__old__fmax__mhz", "doc.md:1")


# (c) the flow's summary block

SUMMARY = """qaccel flow: thesis4x4 -> build/thesis4x4
  slippery, 200 episodes: success rate 0.7250
  Fmax (OpenSTA): 203.0 MHz (thesis 62.5 MHz); 203 M steps/s
  pictures (policy maps, hardware episodes, visits, waveforms + VCD): build/thesis4x4/pictures (4.2 s)
  report: build/thesis4x4/report.md (344 s)"""


def test_the_readme_quotes_the_flow_summary_between_markers():
    path, first, end = figures.summary_block(figures.default_docs())
    assert path.name == "README.md"
    lines = path.read_text().split("\n")[first:end]
    assert lines[0] == "    qaccel flow: thesis4x4 -> build/thesis4x4"
    assert lines[-1].startswith("      report: ") and all(s.startswith("    ") for s in lines)


def test_check_summary_detects_a_changed_line_but_not_a_changed_wall_time(tmp_path):
    doc = tmp_path / "doc.md"
    block = "\n".join("    " + s for s in SUMMARY.splitlines())
    doc.write_text(f"Prints:\n\n<!-- flow-summary -->\n{block}\n<!-- /flow-summary -->\n\nMore.\n")
    before = doc.read_text()
    saved = tmp_path / "stdout.txt"
    saved.write_text(SUMMARY.replace("(344 s)", "(401 s)").replace("(4.2 s)", "(5.9 s)") + "\n")
    status, out = _run("check", "--doc", doc, "--summary", saved, cwd=tmp_path)
    assert status == 0, out
    saved.write_text(SUMMARY.replace("0.7250", "0.7300").replace("(344 s)", "(401 s)") + "\n")
    status, out = _run("check", "--doc", doc, "--summary", saved, cwd=tmp_path)
    assert status == 1 and "doc.md:5: summary line 2" in out and out.count("summary line") == 1, out
    assert _run("update", "--doc", doc, "--summary", saved, cwd=tmp_path)[0] == 0
    assert doc.read_text() == before.replace("0.7250", "0.7300")    # the README's wall times kept
