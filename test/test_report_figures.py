"""Figures readable without the paper: every figure a report writes has a title, axis labels
that name the quantity in words with its unit, and a legend wherever several things are drawn.
The figures are inspected as they are saved (matplotlib's Figure.savefig, patched), from the
report commands run in this process."""

import re

import matplotlib.figure
import pytest

from bushing_ros.cli import main as bushing
from bushing_ros.paths import config_path, default_params

PROGRAM = """\
name: figs
sample_rate: 20 Hz
rest: 60 s
tests:
  - {id: rh4, kind: ramp_hold, amplitude: 4 mm, rise_time: 2 s, hold_until: 65 s}
  - {id: rh4f, kind: ramp_hold, amplitude: 4 mm, rise_time: 0.5 s, hold_until: 65 s}
  - {id: rh4m, kind: ramp_hold, amplitude: 4 mm, rise_time: 1 s, hold_until: 65 s}
  - {id: rh6, kind: ramp_hold, amplitude: 6 mm, rise_time: 2 s, hold_until: 65 s}
  - {id: rh6f, kind: ramp_hold, amplitude: 6 mm, rise_time: 0.5 s, hold_until: 65 s}
  - {id: rh6m, kind: ramp_hold, amplitude: 6 mm, rise_time: 1 s, hold_until: 65 s}
  - {id: rh8, kind: ramp_hold, amplitude: 8 mm, rise_time: 2 s, hold_until: 65 s}
  - {id: rh8f, kind: ramp_hold, amplitude: 8 mm, rise_time: 0.5 s, hold_until: 65 s}
  - {id: rh8m, kind: ramp_hold, amplitude: 8 mm, rise_time: 1 s, hold_until: 65 s}
  - {id: tri, kind: triangle, amplitude: 3 mm, rate: 3 mm/s, cycles: 2}
  - {id: sine, kind: sine, amplitude: 1 mm, frequency: [0.2 Hz, 1 Hz], cycles: 6, offset: 3 mm,
     preload_rise_time: 1 s, preload_hold: 30 s}
"""
WORD = re.compile(r"[A-Za-z]{4,}")     # a word, not a symbol: "force", not "F" or "d"
UNIT = re.compile(r"\([^)]*\)|, [A-Za-z/%°]+")


def _labelled_artists(ax):
    return [a for a in ax.get_lines() + ax.collections + ax.patches + ax.containers
            if not str(a.get_label()).startswith("_")]


def problems(fig):
    out = []
    axes = [ax for ax in fig.axes if ax.get_visible()]
    suptitle = fig._suptitle.get_text() if fig._suptitle is not None else ""
    if not (suptitle or any(ax.get_title() for ax in axes)):
        out.append("no title")
    # panels may be titled by test id when the figure's own title says what is shown
    for text in [suptitle] if suptitle else [ax.get_title() for ax in axes]:
        if text and not WORD.search(text):
            out.append(f"title {text!r} has no words")
    labels = [lab for ax in axes for lab in (ax.get_xlabel(), ax.get_ylabel()) if lab]
    if not any(ax.get_xlabel() for ax in axes) or not any(ax.get_ylabel() for ax in axes):
        out.append("axes without labels")
    for lab in labels:
        if not WORD.search(lab):
            out.append(f"label {lab!r} is a symbol, not a name")
        if not UNIT.search(lab) and "test" not in lab:
            out.append(f"label {lab!r} has no unit")
    several = any(len(_labelled_artists(ax)) >= 2 for ax in axes)
    legends = [ax.get_legend() for ax in axes if ax.get_legend() is not None] + fig.legends
    if several and not legends:
        out.append("several labelled curves but no legend")
    return out


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """The program on the Table 2 bushing with a noisy load cell, and on the friction bushing
    (so that diagnose names a cause and draws its figure)."""
    tmp = tmp_path_factory.mktemp("figs")
    (tmp / "p.yaml").write_text(PROGRAM)
    out = {}
    for name, params in (("log", default_params()),
                         ("friction", config_path("examples", "friction.yaml"))):
        out[name] = tmp / f"{name}.mcap"
        assert bushing(["simulate", "--program", str(tmp / "p.yaml"), "--params", str(params),
                        "--rig", str(config_path("rig", "loadcell_noise.yaml")), "-o",
                        str(out[name])]) == 0
    return out


@pytest.mark.parametrize("command", [
    ["calibrate", "{log}", "--method", "paper", "-o", "{out}/p.yaml", "--report", "{out}/cal"],
    ["report", "{log}", "-o", "{out}/rep"],
    ["diagnose", "{log}", "-o", "{out}/x.yaml", "--report", "{out}/diag", "--quiet"],
    ["diagnose", "{friction}", "-o", "{out}/x.yaml", "--report", "{out}/diag", "--quiet"],
    ["dynamic", "{log}", "--params", "{params}", "--report", "{out}/dyn"],
    ["dynamic", "--params", "{params}", "--datasheet", "{out}/sheet", "--calibration", "{log}"],
])
def test_every_report_figure_is_readable_without_the_paper(monkeypatch, logs, tmp_path,
                                                          command):
    seen = {}
    save = matplotlib.figure.Figure.savefig

    def checked_savefig(fig, fname, *a, **kw):
        # an open file when written atomically (files.save_figure): `.NAME.<random>.part`
        name = str(getattr(fname, "name", fname)).rsplit("/", 1)[-1]
        seen[re.sub(r"^\.(.+)\.[^.]+\.part$", r"\1", name)] = problems(fig)
        return save(fig, fname, *a, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", checked_savefig)
    args = [a.format(out=tmp_path, params=default_params(), **logs) for a in command]
    assert bushing(args) == 0
    assert seen, "no figure written"
    if "{friction}" in command:
        assert "cause_friction.png" in seen
    assert {name: p for name, p in seen.items() if p} == {}


def test_the_checker_catches_a_figure_in_the_papers_symbols():
    """The rule has teeth: 'd (mm)' / 'F (N)' axes, no title, two curves, no legend."""
    fig = matplotlib.figure.Figure()
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1], label="paper")
    ax.plot([0, 1], [1, 0], label="extended")
    ax.set_xlabel("d (mm)")
    ax.set_ylabel("force")
    got = problems(fig)
    assert "no title" in got and "several labelled curves but no legend" in got
    assert "label 'd (mm)' is a symbol, not a name" in got
    assert "label 'force' has no unit" in got
