"""Energy model: the note's test vectors, parameter handling and scenario files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dronemule import energy as en
from dronemule.energy.model import CostParams, RadioParams, Scenario, UavParams, load_scenario
from dronemule.errors import InputError

V60 = 60.0 / 3.6


# --------------------------------------------------------------------------- test vectors
def test_derived_radio_defaults():
    rp = RadioParams()
    assert 10 * math.log10(rp.gain_at_1m) == pytest.approx(-31.68, abs=0.005)
    assert rp.gain_at_1m == pytest.approx(6.798e-4, rel=1e-3)
    assert en.w_to_dbm(rp.noise_power_w) == pytest.approx(-117.03, abs=0.005)
    assert rp.noise_power_w == pytest.approx(1.981e-15, rel=1e-3)
    assert rp.p_max_w == pytest.approx(70.79e-3, rel=1e-3)


@pytest.mark.parametrize("snr_db, km", [(6.0, 8.21), (15.0, 3.58), (0.0, 14.26), (9.0, 6.23),
                                        (12.0, 4.72)])
def test_r_s_max_vectors(snr_db, km):
    assert en.r_s_max(RadioParams(snr_target_db=snr_db)) / 1e3 == pytest.approx(km, abs=0.005)


def test_r_s_max_matches_db_formula():
    rp = RadioParams()
    db = rp.p_max_dbm + 10 * math.log10(rp.gain_at_1m) - rp.snr_target_db \
        - float(en.w_to_dbm(rp.noise_power_w))
    assert db == pytest.approx(97.85, abs=0.01)
    assert en.r_s_max(rp) == pytest.approx(10 ** (db / (10 * rp.eta)), rel=1e-12)


def test_spectral_eff_and_transmit_time():
    assert en.spectral_eff(3.981) == pytest.approx(2.3165, abs=1e-4)
    assert en.spectral_eff(RadioParams().snr_target) == pytest.approx(2.3165, abs=1e-4)
    assert en.transmit_time(RadioParams()) == pytest.approx(1.381, abs=5e-4)
    assert en.transmit_time(RadioParams(bits=4e5)) == en.transmit_time(bits=4e5)


def test_example_1_of_the_paper():
    rp = RadioParams(bits=1e4, bandwidth_hz=22e6, snr_target_db=6.0)
    tc = en.transmit_time(rp)
    assert tc == pytest.approx(1.962e-4, rel=1e-3)
    assert tc * UavParams(speed_kmh=60.0).speed_mps == pytest.approx(3.27e-3, rel=1e-3)


def test_tx_power_and_sensor_energy_vectors():
    assert en.tx_power(1000.0) == pytest.approx(3.669e-4, rel=1e-3)
    assert en.w_to_dbm(en.tx_power(1000.0)) == pytest.approx(-4.35, abs=0.01)
    assert en.sensor_energy(1000.0) == pytest.approx(5.07e-4, rel=2e-3)
    assert en.sensor_energy(8000.0) == pytest.approx(0.0917, rel=1e-3)
    assert 1e6 * en.sensor_energy(8000.0) == pytest.approx(91_745, rel=1e-3)


def test_power_at_r_s_max_is_p_max_and_snr_is_target():
    for snr_db in (0.0, 6.0, 15.0):
        rp = RadioParams(snr_target_db=snr_db)
        rs = en.r_s_max(rp)
        assert en.tx_power(rs, rp) == pytest.approx(rp.p_max_w, rel=1e-12)
        assert en.snr(rs, rp) == pytest.approx(rp.snr_target, rel=1e-12)
        assert en.snr(1000.0, rp, p_g_w=en.tx_power(1000.0, rp)) == pytest.approx(rp.snr_target)


def test_literal_paper_form_beta0_one():
    rp = RadioParams(beta0=1.0, n0_w=1e-12, eta=2.0)
    assert rp.gain_at_1m == 1.0
    assert en.snr(10.0, rp, p_g_w=1.0) == pytest.approx(1.0 / 100 / 1e-12)


def test_antenna_gain_scales_beta0():
    g = RadioParams(tx_gain_dbi=3.0, rx_gain_dbi=2.0).gain_at_1m / RadioParams().gain_at_1m
    assert g == pytest.approx(10 ** 0.5)


def test_rotary_propulsion_vectors():
    u = UavParams(model="rotary")
    k = u.rotor_constants()
    assert k["p0_w"] == pytest.approx(79.86, abs=0.01)
    assert k["pi_w"] == pytest.approx(88.63, abs=0.01)
    assert k["v0_mps"] == pytest.approx(4.03, abs=0.005)
    assert k["u_tip_mps"] == pytest.approx(120.0)
    assert en.propulsion_power(0.0, u) == pytest.approx(168.5, abs=0.05)
    assert en.propulsion_power(V60, u) == pytest.approx(148.65, abs=0.01)
    c, c0 = u.coefficients()
    assert c == pytest.approx(8.92, abs=0.005) and c0 == 0.0
    assert en.uav_energy(30_000.0, u) == pytest.approx(267.6e3, rel=1e-3)
    # minimum power 126.0 W at 10.2 m/s, minimum energy per metre 8.83 J/m at 18.3 m/s
    v = np.linspace(0.5, 40, 40_000)
    p = en.propulsion_power(v, u)
    assert p.min() == pytest.approx(126.0, abs=0.05) and v[p.argmin()] == pytest.approx(10.2, abs=0.05)
    assert (p / v).min() == pytest.approx(8.83, abs=0.005)
    assert v[(p / v).argmin()] == pytest.approx(18.3, abs=0.05)


def test_rotary_match_emax_keeps_e_max_at_d_max():
    u = UavParams(model="rotary", c0_mode="match_emax")
    c, c0 = u.coefficients()
    assert c0 == pytest.approx(54_133, abs=1.0)
    assert en.uav_energy(u.d_max_m, u) == pytest.approx(u.e_max_j)


def test_linear_default_coefficients():
    u = UavParams()
    c, c0 = u.coefficients()
    assert c == pytest.approx(7.1148, abs=1e-4) and c0 == 0.0
    assert en.uav_energy(30_000.0) == pytest.approx(213_444.0)
    assert c * u.speed_mps == pytest.approx(118.6, abs=0.05)
    assert UavParams(c_j_per_m=10.0, c0_j=5.0).coefficients() == (10.0, 5.0)
    assert UavParams(c_j_per_m=10.0, c0_mode="match_emax").coefficients()[1] == \
        pytest.approx(10.0 * 30_000 - 213_444)


def test_cost_per_sensor_and_sum():
    r, d, n = 5000.0, 25_000.0, 8
    es = en.sensor_energy(r)
    e_uav = en.uav_energy(d)
    assert en.cost(r, d, n) == pytest.approx(1e6 * es + e_uav)
    s = CostParams(sensor_term="sum")
    assert en.sensor_term(r, n, cost_params=s) == pytest.approx(n * es)
    assert en.cost(r, d, n, cost_params=s) == pytest.approx(1e6 * n * es + e_uav)
    # per_sensor with B = 4e5 equals sum with B = 5e4 at N = 8 (the note's Fig. 2 remark)
    a = en.cost(r, d, 8, RadioParams(bits=4e5))
    b = en.cost(r, d, 8, RadioParams(bits=5e4), cost_params=s)
    assert a == pytest.approx(b)


def test_vectorised_shapes_and_scalars():
    r = np.linspace(0, 8000, 9)
    assert isinstance(en.sensor_energy(1000.0), float)
    assert en.sensor_energy(r).shape == (9,)
    assert en.cost(r, np.full(9, 20_000.0), 8).shape == (9,)
    assert en.snr(0.0) == math.inf
    assert en.sensor_energy(0.0) == 0.0


@settings(max_examples=60, deadline=None)
@given(r1=st.floats(0.0, 5e4), dr=st.floats(1e-3, 5e4), eta=st.floats(1.5, 4.0),
       snr_db=st.floats(-10, 20))
def test_sensor_energy_rises_with_r(r1, dr, eta, snr_db):
    rp = RadioParams(eta=eta, snr_target_db=snr_db)
    assert en.sensor_energy(r1 + dr, rp) > en.sensor_energy(r1, rp)
    assert en.snr(r1 + dr, rp) < en.snr(r1, rp) or r1 == 0.0


@settings(max_examples=40, deadline=None)
@given(snr_lo=st.floats(-10, 20), d=st.floats(0.01, 10))
def test_r_s_max_falls_with_target_snr(snr_lo, d):
    assert en.r_s_max(RadioParams(snr_target_db=snr_lo + d)) < \
        en.r_s_max(RadioParams(snr_target_db=snr_lo))


# --------------------------------------------------------------------------- params & scenario
def test_params_are_frozen():
    with pytest.raises(AttributeError):
        RadioParams().eta = 3.0  # type: ignore[misc]


@pytest.mark.parametrize("obj", [RadioParams(snr_target_db=15.0, beta0=1e-3),
                                 UavParams(model="rotary", c0_mode="match_emax"),
                                 CostParams(lam=3.0, sensor_term="sum")])
def test_to_dict_from_dict_roundtrip(obj):
    d = obj.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert type(obj).from_dict(d) == obj


def test_scenario_roundtrip_and_derived():
    sc = Scenario(radio=RadioParams(eta=3.0), uav=UavParams(speed_kmh=50.0))
    assert Scenario.from_dict(json.loads(json.dumps(sc.to_dict()))) == sc
    der = sc.derived()
    assert der["radio"]["r_s_max_m"] == pytest.approx(en.r_s_max(sc.radio))
    assert der["uav"]["c_j_per_m"] == pytest.approx(7.1148, abs=1e-4)


@pytest.mark.parametrize("cls, kw, key", [
    (RadioParams, {"eta": 0.0}, "eta"), (RadioParams, {"bits": "x"}, "bits"),
    (RadioParams, {"carrier_hz": math.inf}, "carrier_hz"), (RadioParams, {"beta0": -1.0}, "beta0"),
    (UavParams, {"model": "fixed-wing"}, "model"), (UavParams, {"speed_kmh": True}, "speed_kmh"),
    (UavParams, {"model": "rotary", "c_j_per_m": 5.0}, "c_j_per_m"),
    (UavParams, {"c0_mode": "match_emax", "c0_j": 1.0}, "c0_j"),
    (CostParams, {"lam": -1.0}, "lam"), (CostParams, {"sensor_term": "mean"}, "sensor_term")])
def test_bad_values_raise_input_error(cls, kw, key):
    with pytest.raises(InputError) as ei:
        cls(**kw)
    assert ei.value.field == key


def test_from_dict_unknown_key():
    with pytest.raises(InputError, match="radio.etta"):
        RadioParams.from_dict({"etta": 2.0}, source="s.toml", table="radio")


def test_load_scenario(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[radio]\nsnr_target_db = 15\nbits = 5e4\n'
                 '[uav]\nmodel = "rotary"\nc0_mode = "match_emax"\n'
                 '[cost]\nlam = 1e6\nsensor_term = "sum"\n')
    sc = load_scenario(p)
    assert sc.radio == RadioParams(snr_target_db=15.0, bits=5e4)
    assert isinstance(sc.radio.snr_target_db, float)
    assert sc.uav.model == "rotary" and sc.uav.c0_mode == "match_emax"
    assert sc.cost == CostParams(sensor_term="sum")
    empty = tmp_path / "e.toml"
    empty.write_text("")
    assert load_scenario(empty) == Scenario()


@pytest.mark.parametrize("text, key", [
    ("[radio]\nnoise_figure = 6\n", "radio.noise_figure"),
    ("[uav]\nspeed = 60\n", "uav.speed"),
    ("[cost]\nlambda = 1e6\n", "cost.lambda"),
    ("[planner]\nk = 8\n", "planner"),
    ("title = 'x'\n", "title")])
def test_load_scenario_unknown_key_names_file_and_key(tmp_path, text, key):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(InputError) as ei:
        load_scenario(p)
    msg = str(ei.value)
    assert str(p) in msg and key in msg
    assert ei.value.file == str(p)


def test_load_scenario_bad_value_and_syntax(tmp_path):
    p = tmp_path / "v.toml"
    p.write_text("[radio]\neta = -2\n")
    with pytest.raises(InputError, match=r"v\.toml.*radio\.eta"):
        load_scenario(p)
    p.write_text("[radio\neta = 2\n")
    with pytest.raises(InputError, match="invalid TOML"):
        load_scenario(p)
    p.write_text("radio = 3\n")
    with pytest.raises(InputError, match="radio"):
        load_scenario(p)
    with pytest.raises(InputError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")


def test_load_scenario_extra_tables(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text("[planner]\nk = 8\n[cost]\nlam = 2.0\n")
    sc = load_scenario(p, extra_tables=("planner",))
    assert sc.extra == {"planner": {"k": 8}} and sc.cost.lam == 2.0
