"""The fault campaign of issue 10, short: every fault class a few times on the whole top.

Ref: docs/spec.md §5. ``testbench/faults.py`` builds the top on a faulty cable between
SpiNNaker's two link ends (bus models) and injects one fault at a time; this runs
:data:`FAULTS` of them (seeded) and writes ``build/report/faults.json``, which
``make report`` shows. ``make bench`` runs the long campaign (10,000 faults).
"""

import json

import pytest
from npod import paths
from npod.testbench.faults import CLASSES, FIELDS, format_table, goals, run_campaign

#: Five of every class; about a minute and a half on one core, the build included.
FAULTS = 5 * len(CLASSES)
SEED = 10


@pytest.fixture(scope="module")
def campaign():
    summary = run_campaign(FAULTS, SEED, progress_lines=0)
    print(format_table(summary))
    return summary


@pytest.mark.report
@pytest.mark.xdist_group("faults")
def test_campaign_injects_every_class_and_writes_the_report(campaign):
    written = json.loads(paths.build_dir("report", "faults.json").read_text())
    assert written["classes"] == campaign["classes"]
    assert set(written["classes"]) == set(CLASSES)
    for name, figures in written["classes"].items():
        assert set(FIELDS) <= set(figures), name
        # One-shot ack faults that found no ack to act on are "missed", not injected.
        assert figures["injected"] + figures["missed"] == FAULTS // len(CLASSES), name
        assert figures["injected"] >= FAULTS // len(CLASSES) - 1, (name, figures)
        assert figures["valid_packets"] >= figures["injected"], (name, figures)
    assert written["total"]["injected"] == sum(c["injected"] for c in
                                               written["classes"].values())
    assert written["run"]["seed"] == SEED and written["run"]["faults"] == FAULTS


@pytest.mark.xdist_group("faults")
@pytest.mark.xfail(strict=True, reason="the link does not meet issue 10's goals yet (see "
                                       "/work/notes/faults-findings.md): drop this mark "
                                       "when it does")
def test_campaign_meets_the_goals(campaign):
    missed = [name for name, met in goals(campaign) if not met]
    assert not missed, (f"goals missed: {', '.join(missed)}\n{format_table(campaign)}\n"
                        f"{json.dumps(campaign['failures'], indent=1)}")
