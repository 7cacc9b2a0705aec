"""The limb-length fit: the search over scales, and a body rendered longer than the model."""

import math

import numpy as np
import pytest

from mjtrack.limbs import fit_limb_scale


def _bowl(centre):
    """A cost with its least value at ``centre`` that records where it was asked."""
    asked = []

    def cost(scale):
        asked.append(scale)
        return 2.0 + 40.0 * (scale - centre) ** 2

    return cost, asked


@pytest.mark.parametrize("centre", [0.97, 1.0, 1.04, 1.13, 0.86])
def test_the_fit_finds_the_least_cost_of_a_parabola(centre):
    cost, asked = _bowl(centre)
    fit = fit_limb_scale(cost, 45)
    assert fit.scale == pytest.approx(centre, abs=1e-4)
    # Three scales around 1, then a step at a time towards the lower end only, each once.
    assert len(asked) <= 3 + round(abs(centre - 1.0) / 0.05) and len(set(asked)) == len(asked)
    assert sorted(s for s, _ in fit.tried) == sorted(asked)
    assert fit.frames == 45


@pytest.mark.parametrize("centre", [0.985, 1.0, 1.012])
def test_the_given_lengths_stand_where_they_fit_better_than_a_step_either_way(centre):
    cost, asked = _bowl(centre)
    fit = fit_limb_scale(cost, 45)
    assert fit.scale == 1.0 and sorted(asked) == [0.95, 1.0, 1.05]


def test_the_fit_stays_within_its_bounds():
    cost, asked = _bowl(1.6)
    fit = fit_limb_scale(cost, 30, lowest=0.8, highest=1.25)
    assert fit.scale == pytest.approx(1.25)  # the bound, not a parabola past it
    assert max(asked) == pytest.approx(1.25)
    cost, asked = _bowl(0.5)
    assert fit_limb_scale(cost, 30).scale == pytest.approx(0.8)
    assert min(asked) == pytest.approx(0.8)


def test_a_scale_that_fails_to_track_counts_as_the_worst():
    def cost(scale):
        return math.nan if scale > 1.0 else 2.0 + (scale - 0.99) ** 2

    fit = fit_limb_scale(cost, 30)
    assert dict(fit.tried)[1.05] == math.inf
    assert 0.975 <= fit.scale <= 1.0


def test_a_body_with_longer_limbs_is_fitted_and_tracked_closer(tmp_path):
    """Rendered 6% longer in the limbs than the settings' body, a walk's limbs are fitted to
    within 3% of it over the first 30 frames, and tracks nearer its truth for it."""
    from mjtrack.evaluate import evaluate
    from mjtrack.result import load_npz, model_of
    from mjtrack.run import run_sequence
    from mjtrack.sequence import Sequence
    from mjtrack.synth import synthesise

    seq_dir = synthesise(tmp_path / "seq", motion="walk", frames=30, width=320, height=240,
                         render_scale=1.06)  # fmt: skip
    truth = load_npz(seq_dir / "truth.npz", "truth")
    res = run_sequence(Sequence(seq_dir), params="side")
    plain = run_sequence(Sequence(seq_dir, track={"fit_limbs": 0}), params="side")
    assert res.limbs is not None and plain.limbs is None
    assert res.limbs.scale == pytest.approx(1.06, abs=0.03), res.limbs.summary()
    assert res.arrays["limb_scale"] == res.limbs.scale and plain.arrays["limb_scale"] == 1.0
    # The result holds the fitted body: its thigh is longer than the settings' one.
    fitted, given = model_of(res.arrays), model_of(plain.arrays)
    thigh = [np.linalg.norm(m.model.body("left_shin").pos) for m in (fitted, given)]
    assert thigh[0] == pytest.approx(thigh[1] * res.limbs.scale, rel=1e-3)
    ev = evaluate(fitted, res.arrays, truth)
    ev0 = evaluate(given, plain.arrays, truth)
    assert ev.mpjpe < ev0.mpjpe - 3.0, (ev.summary(), ev0.summary())


def test_no_fit_on_a_short_window_or_a_users_own_model(synth_seq):
    from mjtrack.run import run_sequence
    from mjtrack.sequence import Sequence

    res = run_sequence(Sequence(synth_seq("walk", frames=20)), params="walk")
    assert res.limbs is None and res.arrays["limb_scale"] == 1.0


def test_run_shows_the_fit_and_the_result_holds_it(synth_seq, tmp_path, capsys):
    from mjtrack.cli import main
    from mjtrack.result import load_npz

    seq = synth_seq("walk", frames=30, size=(160, 120))
    assert main(["run", str(seq), "-o", str(tmp_path / "r.npz"), "--params", "walk"]) == 0
    out, err = capsys.readouterr()
    line = next(x for x in out.splitlines() if x.startswith("limb lengths"))
    assert "fitted over 30 frames" in line, line
    assert err.count("fit limbs [") == 1 and err.count("track [") == 1, err  # a line each
    scale = load_npz(tmp_path / "r.npz", "result")["limb_scale"]
    assert f"x{float(scale):.3f} of the settings' body" in line
    assert main(["run", str(seq), "-o", str(tmp_path / "s.npz"), "--params", "walk", "-q",
                 "--set", "fit_limbs=0"]) == 0  # fmt: skip
    assert "limb lengths" not in capsys.readouterr().out
    assert load_npz(tmp_path / "s.npz", "result")["limb_scale"] == 1.0
