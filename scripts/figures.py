"""Figures in the docs, tied to the runs they came from (docs/metrics.md, "Figures in the docs").

    python scripts/figures.py check  [--summary FILE] [--doc FILE]... [--skip PATTERN]... RUN_DIR...
    python scripts/figures.py update [--summary FILE] [--doc FILE]... [--skip PATTERN]... RUN_DIR...

A RUN_DIR holds a ``metrics.json`` (qaccel.report.metrics.write_metrics); give it as ``label=path``
(``flow=build/thesis4x4``, ``layout=build/thesis4x4/layout``) or as a bare path, whose label is then
its folder's name (``build/sweep/4x4_4`` is ``4x4_4``). Every marker's label must be a given run's
or match a ``--skip`` pattern (``--skip layout --skip '*x*_*'``: only the flow's figures). The docs
are README.md and docs/*.md (``--doc`` instead names the files).

A quoted figure carries a marker, an HTML comment right after it (invisible when rendered)::

    203.0 MHz<!-- fig: flow qaccel__fmax__mhz -->
    0.856 mm²<!-- fig: flow qaccel__learn__instance__area *1e-6 -->
    65.9%<!-- fig: layout design__instance__utilization % -->

``fig: LABEL METRIC [SCALE]``: the figure is the last number before the marker (at most 30
characters before it, a unit in between; a number glued to a letter, as the 2 of um2, is not
one), the run is LABEL's, the metric one of qaccel.report.metrics.METRICS. SCALE is ``*FACTOR``
(``*1e-6``: um^2 as mm², updates/s as M updates/s) or ``%`` (a fraction as a percentage). The
printed number's decimals and thousands separators are its format: ``check`` compares the
metric, scaled and rounded to those decimals, with the printed number; ``update`` writes it in
that format. Markers in inline code (between backticks) or fenced code blocks are examples, not
markers.

The flow's printed summary (``qaccel flow``'s stdout; ``--summary FILE``, a saved copy of it) is
checked against the lines between ``<!-- flow-summary -->`` and ``<!-- /flow-summary -->`` (each
on its own line, around the README's indented block), wall times ``(344 s)``, ``(4.2 s)`` ignored.

Exit status: 0 all figures agree (``update``: all written); 1 a figure differs or its metric is
missing or null in the run (``update``: one could not be written), each listed as FILE:LINE;
2 bad input (no metrics.json, an unknown label, a metric not in METRICS, a malformed marker).
"""

import argparse
import fnmatch
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from qaccel.report import metrics as metrics_module  # noqa: E402

MARKER = re.compile(r"<!--\s*fig:\s*(?P<body>.*?)\s*-->")
BODY = re.compile(r"(?P<label>[A-Za-z0-9_.-]+)\s+(?P<metric>[A-Za-z0-9_:]+)(?:\s+(?P<scale>\*[-+0-9.eE]+|%))?")
#: A printed number: not glued to a letter, digit, '.' or ',' before it; thousands separators optional.
NUMBER = re.compile(r"(?<![\w.,])-?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?!\d)")
GAP = 30
SUMMARY_OPEN, SUMMARY_CLOSE = "<!-- flow-summary -->", "<!-- /flow-summary -->"
SECONDS = re.compile(r"\(\d[\d,]*(?:\.\d+)? s\)")


class BadInput(Exception):
    """Input the script cannot work with (exit 2)."""


class Figure:
    """One marked figure: ``path``, ``line`` (1-based), the number's ``span`` in the line, the
    printed ``text``, the run ``label``, the ``metric`` and the ``factor`` applied to it."""

    def __init__(self, path, line, span, text, label, metric, factor):
        self.path, self.line, self.span, self.text = path, line, span, text
        self.label, self.metric, self.factor = label, metric, factor

    def where(self):
        return f"{_show(self.path)}:{self.line}"

    def formatted(self, value):
        """``value`` x factor in the printed number's format (decimals, thousands separators)."""
        decimals = len(self.text.split(".")[1]) if "." in self.text else 0
        out = f"{value * self.factor:{',' if ',' in self.text else ''}.{decimals}f}"
        return out[1:] if re.fullmatch(r"-[0.,]+", out) else out


def _show(path):
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def _in_code(line, pos):
    """True if ``pos`` of ``line`` is inside an inline code span (an odd number of backticks before it)."""
    return line[:pos].count("`") % 2 == 1


def _factor(scale, where):
    if scale is None:
        return 1.0
    if scale == "%":
        return 100.0
    try:
        return float(scale[1:])
    except ValueError:
        raise BadInput(f"{where}: bad scale {scale!r} (expected *FACTOR or %)") from None


def _check_name(metric, where):
    if metric in metrics_module.METRICS:
        return
    renamed = getattr(metrics_module, "RENAMED_PREFIXES", {})
    hint = next((f" (renamed: {new}{metric[len(old):]})" for old, new in renamed.items() if metric.startswith(old)),
                "")
    raise BadInput(f"{where}: {metric} is not a metric of qaccel.report.metrics.METRICS{hint}")


def _figure(path, n, line, m):
    """The :class:`Figure` of marker match ``m`` on line ``n`` of ``path``."""
    where = f"{_show(path)}:{n}"
    body = BODY.fullmatch(m.group("body"))
    if body is None:
        raise BadInput(f"{where}: malformed marker {m.group(0)!r} (expected <!-- fig: LABEL METRIC [SCALE] -->)")
    _check_name(body.group("metric"), where)
    start = max(0, m.start() - GAP - 40)
    prev = [p for p in MARKER.finditer(line) if p.end() <= m.start()]
    start = max(start, prev[-1].end() if prev else 0)
    nums = [x for x in NUMBER.finditer(line, start, m.start()) if m.start() - x.end() <= GAP]
    if not nums:
        raise BadInput(f"{where}: no number within {GAP} characters before {m.group(0)!r}")
    num = nums[-1]
    return Figure(path, n, num.span(), num.group(0), body.group("label"), body.group("metric"),
                  _factor(body.group("scale"), where))


def parse_figures(path):
    """Every marked figure of the markdown file ``path`` (markers in code are skipped); raises
    :class:`BadInput` on a malformed marker or a metric not in METRICS."""
    figures, fenced = [], False
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if fenced:
            continue
        for m in MARKER.finditer(line):
            if not _in_code(line, m.start()):
                figures.append(_figure(path, n, line, m))
    return figures


def load_runs(specs):
    """``label=path`` (or ``path``: label = its folder's name) -> {label: metrics dict}."""
    runs = {}
    for spec in specs:
        label, _, path = spec.partition("=") if "=" in spec else (Path(spec).resolve().name, "", spec)
        f = Path(path) / "metrics.json"
        if not f.is_file():
            raise BadInput(f"{spec}: no metrics.json in {path}")
        if label in runs:
            raise BadInput(f"{spec}: label {label} given twice")
        try:
            runs[label] = json.loads(f.read_text())
        except json.JSONDecodeError as e:
            raise BadInput(f"{f}: not JSON ({e})") from None
    return runs


def _value(fig, runs):
    """(the run's value, None) or (None, why it has none)."""
    run = runs[fig.label]
    if fig.metric not in run:
        return None, f"{fig.metric} is missing from run {fig.label}"
    v = run[fig.metric]
    if v is None or isinstance(v, (dict, list, str)):
        return None, f"{fig.metric} is {json.dumps(v)} in run {fig.label}"
    return v, None


def figure_problems(figures, runs, fix):
    """Check (or, with ``fix``, rewrite in place) ``figures`` against ``runs``; returns the problem
    lines left (figures that differ when checking; figures without a value)."""
    problems, edits = [], {}
    for fig in figures:
        value, why = _value(fig, runs)
        if why:
            problems.append(f"{fig.where()}: {fig.text}: {why}")
            continue
        want = fig.formatted(value)
        if want == fig.text:
            continue
        if fix:
            edits.setdefault(fig.path, []).append((fig, want))
            print(f"{fig.where()}: {fig.text} -> {want} ({fig.label} {fig.metric})")
        else:
            problems.append(f"{fig.where()}: {fig.text} differs from run {fig.label}: {fig.metric} = {value!r} "
                            f"(printed as {want})")
    for path, changes in edits.items():
        _apply(path, changes)
    return problems


def _apply(path, changes):
    lines = Path(path).read_text().split("\n")
    for fig, want in sorted(changes, key=lambda c: (c[0].line, -c[0].span[0])):
        a, b = fig.span
        line = lines[fig.line - 1]
        lines[fig.line - 1] = line[:a] + want + line[b:]
    Path(path).write_text("\n".join(lines))


def summary_block(docs):
    """(path, first line index, end index) of the lines between the summary markers: exactly one
    such block in ``docs``; raises :class:`BadInput` otherwise."""
    found = []
    for path in docs:
        lines = Path(path).read_text().split("\n")
        opens = [i for i, s in enumerate(lines) if s.strip() == SUMMARY_OPEN]
        closes = [i for i, s in enumerate(lines) if s.strip() == SUMMARY_CLOSE]
        if len(opens) != len(closes) or any(c < o for o, c in zip(opens, closes)):
            raise BadInput(f"{_show(path)}: unmatched {SUMMARY_OPEN} / {SUMMARY_CLOSE}")
        found += [(path, o + 1, c) for o, c in zip(opens, closes)]
    if len(found) != 1:
        raise BadInput(f"{len(found)} blocks {SUMMARY_OPEN} ... {SUMMARY_CLOSE} in {', '.join(map(_show, docs))} "
                       "(expected one)")
    return found[0]


def read_summary(path):
    """The summary lines of a saved ``qaccel flow`` stdout: from its last ``qaccel flow:`` line on."""
    try:
        lines = Path(path).read_text().splitlines()
    except OSError as e:
        raise BadInput(f"--summary {path}: {e.strerror}") from None
    starts = [i for i, s in enumerate(lines) if s.startswith("qaccel flow: ")]
    if not starts:
        raise BadInput(f"--summary {path}: no 'qaccel flow: ' line (expected a saved qaccel flow stdout)")
    out = lines[starts[-1]:]
    while out and not out[-1].strip():
        out.pop()
    return out


def _same_line(a, b):
    """True if summary lines ``a`` and ``b`` (None: absent) agree but for wall times."""
    return a is not None and b is not None and SECONDS.sub("(s)", a) == SECONDS.sub("(s)", b)


def summary_problems(docs, summary_file, fix):
    """Check (or rewrite) the README's summary block against ``summary_file``; returns the problem lines."""
    path, first, end = summary_block(docs)
    want = read_summary(summary_file)
    lines = Path(path).read_text().split("\n")
    block = [s for s in lines[first:end] if s.strip()]
    have = [s[4:] if s.startswith("    ") else s for s in block]
    rows = [i for i in range(first, end) if lines[i].strip()]
    problems = []
    for k in range(max(len(have), len(want))):
        a = have[k] if k < len(have) else None
        b = want[k] if k < len(want) else None
        if not _same_line(a, b):
            n = rows[k] + 1 if k < len(rows) else end + 1
            problems.append(f"{_show(path)}:{n}: summary line {k + 1}: README {a!r}, run {b!r}")
    if fix and problems:
        # lines equal but for wall times keep the README's (no churn), the others become the run's
        keep = [have[k] if k < len(have) and _same_line(have[k], b) else b for k, b in enumerate(want)]
        lines[first:end] = ["    " + s for s in keep]
        Path(path).write_text("\n".join(lines))
        print(f"{_show(path)}:{first + 1}: flow summary block rewritten ({len(problems)} lines)")
        return []
    return problems


def default_docs():
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def run(args):
    """The command ``args`` (parsed); returns the exit status."""
    docs = [Path(d) for d in args.doc] if args.doc else default_docs()
    for d in docs:
        if not d.is_file():
            raise BadInput(f"--doc {d}: no such file")
    runs = load_runs(args.runs)
    figures = [f for d in docs for f in parse_figures(d)
               if not any(fnmatch.fnmatchcase(f.label, pattern) for pattern in args.skip)]
    if not runs:  # --summary alone: the markers are parsed (and must be valid), not checked
        figures = []
    for f in figures:
        if f.label not in runs:
            raise BadInput(f"{f.where()}: unknown label {f.label} (runs given: {', '.join(runs)}; "
                           f"--skip {f.label} to leave its figures out)")
    fix = args.command == "update"
    problems = summary_problems(docs, args.summary, fix) if args.summary else []
    problems += figure_problems(figures, runs, fix)
    for p in problems:
        print(p)
    if problems:
        print(f"figures.py {args.command}: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    print(f"figures.py {args.command}: {len(figures)} figures" + (" and the flow summary" if args.summary else "")
          + (" up to date" if fix else " agree with the runs"))
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(description="Check or update the figures the docs quote against runs' "
                                            "metrics.json (see the module docstring).")
    p.add_argument("command", choices=("check", "update"))
    p.add_argument("runs", nargs="*", metavar="RUN_DIR", help="label=path or path of a folder with metrics.json")
    p.add_argument("--summary", metavar="FILE", help="a saved copy of qaccel flow's stdout")
    p.add_argument("--doc", action="append", default=[], metavar="FILE", help="a markdown file (default: "
                   "README.md and docs/*.md)")
    p.add_argument("--skip", action="append", default=[], metavar="LABEL",
                   help="leave out the figures of the labels matching this pattern (fnmatch: layout, '*x*_*')")
    args = p.parse_intermixed_args(argv)
    if not args.runs and not args.summary:
        p.error("give a RUN_DIR or --summary FILE")
    try:
        return run(args)
    except BadInput as e:
        print(f"figures.py: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
