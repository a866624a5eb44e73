"""``fabgen calibrate friction``: mu by the capstan equation over the wraps, per channel type."""

import pytest
from typer.testing import CliRunner

from calibration_synthetic import TRUE_MU
from calibration_synthetic import friction_csv as readings
from conftest import SIXTH
from fabgen.cli import app
from fabgen.pipeline import calibrate_coupons, calibrate_friction

runner = CliRunner()


@pytest.fixture(scope="module")
def coupons(tmp_path_factory):
    folder = tmp_path_factory.mktemp("friction") / "coupons"
    return folder, calibrate_coupons(SIXTH, folder, infill_pct=(20, 50), repeats=1).result.manifest


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_synthetic_capstan_readings_give_back_mu_within_0_01(tmp_path, coupons, seed):
    (tmp_path / "f.csv").write_text(readings(coupons[1], seed))
    results = calibrate_friction(tmp_path / "f.csv", coupons[0], tmp_path / "mu.csv").result
    assert {r.channel for r in results} == set(TRUE_MU)
    for r in results:
        assert r.mu == pytest.approx(TRUE_MU[r.channel], abs=0.01)
        assert r.n == 6 and r.mu_se < 0.01
    text = (tmp_path / "mu.csv").read_text()
    assert "channel,mu,mu_se,n,r2,turning_deg" in text and "module.tendon.friction: {mu:" in text


def test_exact_readings_give_mu_to_round_off_and_the_switched_channels_own_turning_counts(tmp_path, coupons):
    (tmp_path / "f.csv").write_text(readings(coupons[1], 0, error_g=0.0))
    results = {r.channel: r for r in calibrate_friction(tmp_path / "f.csv", coupons[0], tmp_path / "mu.csv").result}
    for channel, mu in TRUE_MU.items():
        assert results[channel].mu == pytest.approx(mu, abs=2e-4)  # pulls written to 0.1 g
    assert results["switched"].turning_deg > 100


HEADER = "channel,wrap_deg,mass_g,pull_g\n"
GOOD = HEADER + "drum,90,50,60.3\ndrum,180,50,72.9\n"


@pytest.mark.parametrize("text,message", [
    (GOOD.replace("drum,180", "pulley,180"), "f.csv row 3, column channel: must be one of drum, straight, switched"),
    (GOOD.replace("drum,180", "drum,-180"), "f.csv row 3, column wrap_deg: must be 0 or more degrees, got '-180'"),
    (GOOD.replace(",72.9", ",0"), "f.csv row 3, column pull_g: must be more than 0 g, got '0'"),
    (GOOD.replace(",50,72.9", ",nan,72.9"), "f.csv row 3, column mass_g: must be a finite number, got 'nan'"),
    (HEADER + "drum,90,50,60.3\n", "f.csv row 2, column channel: drum has a single reading"),
    (GOOD.replace("90,", "0,").replace("180,", "0,"), "f.csv row 2, column wrap_deg: every drum reading has no wrap"),
])
def test_bad_friction_rows_are_one_line_naming_row_and_column(tmp_path, coupons, text, message):
    (tmp_path / "f.csv").write_text(text)
    done = runner.invoke(app, ["calibrate", "friction", str(tmp_path / "f.csv"), "--coupons", str(coupons[0]),
                               "--out", str(tmp_path / "mu.csv")])
    assert done.exit_code == 2 and done.stderr.startswith(f"error: {message}"), done.stderr
    assert done.stderr.count("\n") == 1 and not (tmp_path / "mu.csv").exists()


def test_the_command_prints_one_line_per_channel(tmp_path, coupons):
    (tmp_path / "f.csv").write_text(readings(coupons[1], 0))
    done = runner.invoke(app, ["calibrate", "friction", str(tmp_path / "f.csv"), "--coupons", str(coupons[0]),
                               "--out", str(tmp_path / "mu.csv")])
    assert done.exit_code == 0, done.output
    lines = done.stdout.splitlines()
    assert [line.split(":")[0] for line in lines[:3]] == ["drum", "straight", "switched"]
    assert lines[-1] == f"wrote {tmp_path / 'mu.csv'}"
