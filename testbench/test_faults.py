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
@pytest.mark.xfail(strict=True, reason="the link does not meet issue 10's goals yet (no "
                                       "stalls, at most 1 packet lost per fault: README, "
                                       "'Not yet done'): drop this mark when it does")
def test_campaign_meets_the_goals(campaign):
    missed = [name for name, met in goals(campaign) if not met]
    assert not missed, (f"goals missed: {', '.join(missed)}\n{format_table(campaign)}\n"
                        f"{json.dumps(campaign['failures'], indent=1)}")


def test_the_first_faults_of_a_plan_do_not_depend_on_its_length():
    # The findings' reproduce commands (`--faults k+1`) rely on it.
    from npod.testbench.faults import plan
    classes = list(CLASSES)
    long = plan(classes, 10 * len(classes) + 7, seed=3)
    assert plan(classes, 31, seed=3) == long[:31]
    assert plan(classes, 31, seed=4) != long[:31]
    for k in range(10):                 # every block has every class once
        assert sorted(long[k * len(classes):(k + 1) * len(classes)]) == sorted(classes)


def test_the_wait_meter_keeps_the_longest_unanswered_symbol():
    from npod.testbench.faults import WaitMeter
    m = WaitMeter()
    m.symbol(100)
    m.answer(130)                       # answered after 30
    m.answer(500)                       # an ack nobody waited for: no wait
    m.symbol(600)
    assert m.peek(700) == 100           # still waiting
    m.symbol(650)                       # a next symbol ends the wait (a recovery EOP)
    assert m.longest == 50
    m.restart()
    assert m.peek(650) == 0 and m.peek(660) == 10


def test_summary_per_class():
    from npod.testbench.faults import summarise
    rec = dict(hit=True, valid=10, lost=2, phantoms=1, duplicates=0, phantom_gaits=0,
               phantom_events=0, stall_tx=False, stall_rx=True, gait_fail=False,
               recovery_ps=5_000_000)
    raw = {"records": [dict(rec, i=0, **{"class": "rx_glitch"}),
                       dict(rec, i=1, lost=0, phantoms=0, stall_rx=False, recovery_ps=None,
                            hit=False, **{"class": "rx_glitch"}),
                       dict(rec, i=2, lost=1, phantoms=0, stall_rx=False, gait_fail=True,
                            **{"class": "tx_lone"})],
           "outside": {"lost": 0, "phantoms": 0}, "repairing": {}}
    s = summarise(raw, ["rx_glitch", "tx_lone"])
    g = s["classes"]["rx_glitch"]
    assert (g["injected"], g["missed"], g["valid_packets"], g["lost"], g["phantom_commands"],
            g["stalls"], g["max_lost_per_fault"]) == (1, 1, 20, 2, 1, 1, 2)
    assert g["max_recovery_us"] == 1200.0          # never recovered: the cap
    assert s["classes"]["tx_lone"]["gait_failures"] == 1
    assert s["total"]["lost"] == 3 and s["total"]["stalls"] == 1
    assert [met for _, met in goals(s)] == [False, False, False, False, True]


@pytest.mark.parametrize("args, message", [
    (["--faults", "0"], "--faults must be at least 1, not 0"),
    (["--faults", "3", "--classes", "rx_glitch,bogus"], "unknown fault class(es) bogus"),
])
def test_campaign_bad_options_say_what_was_given(tmp_path, args, message):
    import os
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "npod.testbench.faults", *args], cwd=tmp_path,
                       capture_output=True, text=True,
                       env={**os.environ, "NPOD_BUILD_DIR": str(tmp_path / "build")})
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and message in r.stderr, r.stderr
    assert not (tmp_path / "build" / "report").exists()
