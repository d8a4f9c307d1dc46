"""The explorable pages' parts without a browser: the Envelope FMU's exact extremes as the report
reads them, the full-rate windows, the trace they leave unchanged, the overview's folding, the
heatmap labels' contrast, and the CLI's --version and plain help."""
import numpy as np
import pytest

from psmc_cosim import __version__, interactive
from psmc_cosim.cli import build_parser, main
from psmc_cosim.cosim import scenarios
from psmc_cosim.report import measure, plotted
from psmc_cosim.sweep import html as sweep_html
from psmc_cosim.sweep import runner


@pytest.fixture(scope="module")
def short_sine(fmu_dir):
    """A 30 ms sine run of the report (traced: the Envelope FMU and the full-rate windows) as the
    report runs it, and its job."""
    run = scenarios.Run("short_sine", "sine", 0.03, 0.03)
    job = next(measure.plan([run], True, fmu_dir))[0]
    return measure.run_one(job), job


def test_windows_hold_every_step_at_the_events(short_sine):
    o, job = short_sine
    assert [label for _, _, label in job.windows] == ["start: reaching", "steady stretch (Figs. 8-9)"]
    k0 = (round(0.015 / o.step) - plotted.WINDOW_LEAD) // measure.RECORD_EVERY * measure.RECORD_EVERY
    assert [(a, b) for a, b, _ in job.windows] == [(0, plotted.WINDOW_STEPS), (k0, k0 + plotted.WINDOW_STEPS)]
    for (_, w), (a, b, _) in zip(o.windows, job.windows):
        assert len(w) == b - a + 1 and np.allclose(np.diff(w.index.to_numpy()), o.step)
        on_grid = o.frame.loc[o.frame.index.isin(w.index)]   # the trace's points inside the window
        assert len(on_grid) == (b - a) // measure.RECORD_EVERY + 1
        assert np.array_equal(w.loc[on_grid.index].to_numpy(), on_grid.to_numpy())


def test_envelope_is_the_min_and_max_of_every_step_of_each_bucket(short_sine):
    """On each bucket inside a window, the Envelope FMU's lo and hi equal the extremes of the
    window's every-step samples of that bucket: for a signal, and for a difference q - q_d."""
    o, _ = short_sine
    checked = 0
    for name, values in (("controller.u", lambda w: w["controller.u"]),
                         ("plant.q-reference.q_d", lambda w: w["plant.q"] - w["reference.q_d"])):
        env = o.envelope[name]
        for _, w in o.windows:
            x = values(w).to_numpy()
            for start in env.index[(env.index >= w.index[0] - 1e-12) & (env.index < w.index[-1] - 1e-12)]:
                k = int(round((start - w.index[0]) / o.step))
                bucket = x[k:k + measure.RECORD_EVERY]
                assert len(bucket) == measure.RECORD_EVERY
                assert (env.loc[start, "lo"], env.loc[start, "hi"]) == (bucket.min(), bucket.max())
                checked += 1
    assert checked == 2 * 2 * plotted.WINDOW_STEPS // measure.RECORD_EVERY
    u = o.envelope["controller.u"]
    assert (u["hi"] - u["lo"]).max() > 0 and np.all(u["hi"] >= u["lo"])


def test_windows_and_envelope_leave_the_trace_and_the_monitor_unchanged(short_sine):
    """The report's numbers: the trace every RECORD_EVERY-th step and the Monitor's outputs are
    the same with and without the full-rate windows and the envelope reads."""
    o, job = short_sine
    frame, monitor, reason, _ = runner.trace(job.loop, job.params, job.columns, measure.RECORD_EVERY)
    assert reason == "" and frame.equals(o.frame) and monitor == o.monitor


def test_fold_is_exact_over_whole_buckets():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(5000, 10))   # 5000 buckets of 10 samples
    env = interactive.fold(0.0, 1e-3, x.min(axis=1), x.max(axis=1), columns=700)
    per = -(-5000 // 700)
    assert env.dt == pytest.approx(per * 1e-3) and len(env.lo) == -(-5000 // per)
    for c in (0, 1, 350, len(env.lo) - 1):
        chunk = x[c * per:(c + 1) * per]
        assert (env.lo[c], env.hi[c]) == (chunk.min(), chunk.max())
    t, line = interactive.zigzag(env)   # the static SVG's line: each column's min and max at its centre
    assert np.array_equal(t[::2], t[1::2]) and np.all(np.diff(t[::2]) > 0)
    assert np.array_equal(np.minimum(line[::2], line[1::2]), env.lo) and np.array_equal(np.maximum(line[::2], line[1::2]), env.hi)


def test_plot_fragment_carries_its_data_inline():
    series = interactive.Series("x </script> y", envelope=interactive.envelope_of(np.linspace(0, 1, 11), np.arange(11.0)))
    html = str(interactive.plot([series], "t", "m", svg="<svg>static</svg>"))
    assert 'class="psmc-plot"' in html and "<svg>static</svg>" in html
    assert html.count("</script>") == 1  # the label cannot close the data's script element
    assets = str(interactive.assets())
    assert "uPlot" in assets and "<link" not in assets and "src=" not in assets


@pytest.mark.parametrize("cmap", ["viridis", "magma", "coolwarm", "Greys"])
def test_heatmap_label_colour_contrasts_at_least_4_5_to_1(cmap):
    from matplotlib import colormaps

    cells = colormaps[cmap](np.linspace(0, 1, 256))
    ratios = [sweep_html.contrast(c, (0, 0, 0) if sweep_html.label_colour(c) == "k" else (1, 1, 1)) for c in cells]
    assert min(ratios) >= 4.5
    assert sweep_html.contrast((1, 1, 0), (1, 1, 1)) < 4.5  # white on yellow, the old label, does not


def test_version_and_plain_help(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == f"psmc-cosim {__version__}"
    text = build_parser().format_help()
    assert "``" not in text and "psmc build | simulate" in text
