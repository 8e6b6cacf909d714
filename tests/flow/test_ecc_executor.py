"""The flow's fault campaigns (qaccel.flow.ecc.flow_campaigns) as tasks on a local Dask cluster give the
campaigns of a plain loop over codes and flip counts calling qaccel.runs.faults.campaign, in the same
order; two workers building the same Verilator design at once into a fresh cache leave it whole (one
folder per design, no half-built folder). No tool is skipped when missing (as in CI)."""

from dataclasses import replace

import pytest

from qaccel import ecc as code
from qaccel.backends.verilator.build import MARKER
from qaccel.flow import ecc as ecc_flow
from qaccel.maps import load_map
from qaccel.pack import pack
from qaccel.qtable import from_gymnasium
from qaccel.runconfig import RunConfig
from qaccel.runs import faults as fl
from qaccel.runs.executor import TaskFailed
from qaccel.thesis import FIG_3_9_GYM

GRID = load_map("thesis4x4")
Q = from_gymnasium(FIG_3_9_GYM)
IMAGE = pack(GRID, Q)
UPSETS = {1: 12, 2: 6}


def plain_loop(cache):
    """The campaigns as the flow ran them before the executor: a loop in this process."""
    base = RunConfig.make(ecc_flow.FLOW_CAMPAIGN_EPISODES, ecc_flow.FLOW_CAMPAIGN_STEPS,
                          ecc_flow.FLOW_CAMPAIGN_EPSILON, slippery=True)
    wants = fl.reference(GRID, Q, base, max(UPSETS.values()))
    return [fl.campaign(GRID, Q, IMAGE, replace(base, ecc=mode), n, bits=bits, wants=wants, cache=cache)
            for mode in code.MODES for bits, n in sorted(UPSETS.items())]


def comparable(campaigns):
    """``as_json()`` of each campaign without its wall-clock ``seconds``."""
    return [{k: v for k, v in c.as_json().items() if k != "seconds"} for c in campaigns]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A Verilator cache for this module: empty when the first test starts."""
    return tmp_path_factory.mktemp("verilator-cache")


def test_campaigns_on_the_cluster_equal_the_plain_loop(tmp_path, cache):
    # cache fresh: the first two tasks (no code, 1 and 2 bits) build the same design at once
    on_cluster = ecc_flow.flow_campaigns(GRID, Q, IMAGE, upsets=UPSETS, workdir=tmp_path / "w", jobs=2, cache=cache)
    folders = sorted(p for p in cache.iterdir() if not p.name.startswith("runtime-"))
    assert len(folders) == len(code.MODES)          # one build per code, whichever worker finished it
    assert all((f / MARKER).is_file() and (f / "sim").is_file() for f in folders)
    assert not [p for p in cache.iterdir() if ".tmp-" in p.name]
    want = plain_loop(cache)
    assert comparable(on_cluster) == comparable(want)
    assert [(c.ecc, c.bits, c.runs) for c in on_cluster] == [(m, b, UPSETS[b]) for m in code.MODES for b in (1, 2)]
    assert {c.injected + c.controls for c in on_cluster} == set(UPSETS.values()) and all(
        c.unexpected == 0 for c in on_cluster)
    assert sum(c.silent for c in on_cluster if c.ecc == "none") > 0      # the upsets do something
    assert (tmp_path / "w" / "secded_2" / "upsets.txt").is_file()       # each task's own workdir
    here = ecc_flow.flow_campaigns(GRID, Q, IMAGE, upsets=UPSETS, jobs=1, cache=cache)
    assert comparable(here) == comparable(want)


def test_a_failing_campaign_names_its_code_and_the_others_run(tmp_path, cache):
    with pytest.raises(TaskFailed) as err:      # 0 upsets: plan refuses it (bad input, exit 2)
        ecc_flow.flow_campaigns(GRID, Q, IMAGE, upsets={1: 2, 2: 0}, workdir=tmp_path, jobs=1, cache=cache)
    e = err.value
    assert e.index == 1 and e.exit_status == 2 and "--upsets 0: expected at least 1" in str(e)
    assert str(e).startswith("fault campaigns: task 1 (('none', 2, 0,")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["none_1", "parity_1", "secded_1"]
