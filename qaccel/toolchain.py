"""The pinned toolchain (docs/toolchain.md): which tool versions the figures were made with.

The Python tools whose output the figures and tests depend on (Amaranth and its
Yosys, the YoWASP Yosys and nextpnr builds, the SMT solver) are pinned with
``==`` in ``pyproject.toml``; :func:`pins` reads those pins back from the
installed package's metadata, :func:`versions` says what is installed now
(the pinned Python packages and the Debian tools of ``scripts/install.sh``).
Every ``metrics.json`` carries :func:`versions` under ``"tools"`` and every
``report.md`` a table of it (:func:`markdown`), so a figure always names the
tools that made it.
"""

import functools
import re
import shutil
import subprocess
from importlib import metadata

#: The Debian packages of scripts/install.sh whose output figures depend on.
DEBIAN_TOOLS = ("iverilog", "verilator", "opensta", "qflow-tech-osu018", "qflow", "graywolf", "qrouter",
                "magic", "netgen-lvs")


@functools.cache
def pins():
    """Package name -> the version ``pyproject.toml`` pins it to with ``==`` (test extras included)."""
    out = {}
    for req in metadata.requires("qaccel") or []:
        m = re.match(r"\s*([A-Za-z0-9_.-]+)\s*==\s*([^\s;,]+)", req)
        if m:
            out[m.group(1).lower()] = m.group(2)
    return out


def _installed(name):
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


@functools.cache
def _debian_versions():
    if shutil.which("dpkg-query") is None:
        return {}
    proc = subprocess.run(["dpkg-query", "-W", "-f", "${Package} ${Version}\\n", *DEBIAN_TOOLS],
                          stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                          text=True, timeout=60)
    return dict(line.split(" ", 1) for line in proc.stdout.splitlines() if " " in line and line.split(" ", 1)[1])


def versions():
    """Tool -> installed version (None: not installed): the pinned Python packages, then the Debian tools."""
    out = {name: _installed(name) for name in sorted(pins())}
    deb = _debian_versions()
    out.update({f"debian:{name}": deb.get(name) for name in DEBIAN_TOOLS})
    return out


def drift():
    """The pinned packages whose installed version differs from the pin: name -> (pinned, installed)."""
    return {name: (want, _installed(name)) for name, want in pins().items() if _installed(name) != want}


def markdown():
    """The ``## Tools`` section of a ``report.md``: every tool and its version."""
    lines = ["## Tools", "", "The figures above were made with these versions (`pyproject.toml` pins the Python "
             "ones; docs/toolchain.md):", "", "| tool | version |", "|---|---|"]
    lines += [f"| {name} | {v or 'not installed'} |" for name, v in versions().items()]
    return lines + [""]
