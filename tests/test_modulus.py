"""Complex modulus models: paper end points, model identities, causality, the table model.

Sources: the paper's tread (Andersson & Kropp 2008, sec. 3, doi:10.1016/j.jsv.2008.04.013; see
docs/design.md): E = 25 MPa at 0 Hz, 50 + 25i MPa at 25.6 kHz; the literal linear ramp between
these (not causal). WLF: Williams, Landel & Ferry 1955, doi:10.1021/ja01619a008, with the
'universal' constants C1 = 8.86, C2 = 101.6 K used as defaults.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from tyreroad.errors import ConfigError, InputError, TyreroadError
from tyreroad.tread_model.config import ModulusConfig
from tyreroad.tread_model.modulus import (
    CausalityWarning,
    ConstantModulus,
    FractionalZenerModulus,
    ModulusWarning,
    PronyModulus,
    TableModulus,
    ZenerModulus,
    modulus_from_config,
    read_table,
    wlf_shift,
)

F_TOP = 25.6e3  # [Hz] the paper's highest frequency (half of 51.2 kHz)
OMEGA_ALL = 2 * np.pi * np.concatenate([[0.0], np.logspace(-2, 7, 400)])  # 0..1e7 Hz


def zener_default() -> ZenerModulus:
    return modulus_from_config(ModulusConfig())


def sampled_table(model, freq, **kw) -> TableModulus:
    e = model(2 * np.pi * freq)
    return TableModulus(freq, e.real, e.imag, **kw)


def ramp(freq):
    """The paper's literal description: E' 25 -> 50 MPa and E'' 0 -> 25 MPa linearly to 25.6 kHz."""
    return 25e6 + 25e6 * freq / F_TOP, 25e6 * freq / F_TOP


# ---------------------------------------------------------------------------------------------
# analytic models
# ---------------------------------------------------------------------------------------------


def test_zener_default_hits_paper_end_points():
    """25 MPa at 0 Hz exactly; 50 + 25i MPa at 25.6 kHz to the 4 digits of tau = 6.217 us
    (omega tau = 1 + 6.5e-6 there, so E' = 50.00004 MPa: rtol 1e-5). E'' peaks at omega tau = 1,
    so the offset enters it squared: measured 1.3e-12, rtol 2e-11 (was 1e-5)."""
    m = zener_default()
    assert m.model == "zener"
    assert m.static == 25e6
    assert m(np.array([0.0]))[0] == 25e6
    e_top = m(np.array([2 * np.pi * F_TOP]))[0]
    assert e_top.real == pytest.approx(50e6, rel=1e-5)
    assert e_top.imag == pytest.approx(25e6, rel=2e-11)


def test_one_term_prony_equals_zener():
    """E_r + E_1 i w tau/(1 + i w tau) is the Zener model with E0 = E_r, Einf = E_r + E_1:
    the same arithmetic up to association, rtol 1e-14."""
    z = ZenerModulus(25e6, 75e6, 6.217e-6)
    p = PronyModulus(25e6, [50e6], [6.217e-6])
    np.testing.assert_allclose(p(OMEGA_ALL), z(OMEGA_ALL), rtol=1e-14)
    # the config defaults of the prony model are this one-term series
    np.testing.assert_allclose(
        modulus_from_config(ModulusConfig(model="prony"))(OMEGA_ALL), z(OMEGA_ALL), rtol=1e-14
    )


def test_fractional_zener_at_alpha_one_is_zener():
    """(i x)^1 evaluated as x e^{i pi/2} differs from i x by cos(pi/2) = 6e-17: rtol 1e-13."""
    z = ZenerModulus(25e6, 75e6, 6.217e-6)
    f = FractionalZenerModulus(25e6, 75e6, 6.217e-6, 1.0)
    np.testing.assert_allclose(f(OMEGA_ALL), z(OMEGA_ALL), rtol=1e-13, atol=0)


def relaxation_models():
    return [
        ZenerModulus(25e6, 75e6, 6.217e-6),
        FractionalZenerModulus(25e6, 75e6, 6.217e-6, 0.3),
        FractionalZenerModulus(25e6, 75e6, 1e-4, 0.7),
        PronyModulus(10e6, [5e6, 20e6, 40e6, 1e6], [1e-7, 1e-5, 1e-3, 1e-1]),
    ]


def all_models():
    freq = np.logspace(1, 6, 41)
    return [
        ConstantModulus(30e6),
        *relaxation_models(),
        sampled_table(ZenerModulus(25e6, 75e6, 6.217e-6), freq),
    ]


def test_loss_non_negative_and_static_real():
    """Passivity for e^{i omega t}: E'' >= 0 at every omega >= 0 (0..1e7 Hz), E(0) real, and
    E(-omega) = conj E(omega)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModulusWarning)  # the table is used beyond its range
        for m in all_models():
            e = m(OMEGA_ALL)
            assert np.all(e.imag >= 0), m.describe()
            assert e[0].imag == 0 and e[0].real == pytest.approx(m.static, rel=1e-12)
            np.testing.assert_array_equal(m(-OMEGA_ALL), np.conj(e))


def test_storage_non_decreasing_for_relaxation_models():
    """A non-negative relaxation spectrum makes E' non-decreasing in frequency (each Debye term
    x^2/(1+x^2) is); strict to rounding: differences >= -1e-9 of E'."""
    for m in relaxation_models():
        e = m(OMEGA_ALL).real
        assert np.all(np.diff(e) >= -1e-9 * e[1:]), m.describe()
        # relaxed and unrelaxed limits
        assert e[0] == pytest.approx(m.static, rel=1e-14)


def test_describe_is_one_line():
    for m in all_models():
        text = m.describe()
        assert text and "\n" not in text
        assert m.model in text


# ---------------------------------------------------------------------------------------------
# table model
# ---------------------------------------------------------------------------------------------


def test_kk_check_silent_for_zener_samples():
    """Tables sampled from causal models (Zener; a broad fractional Zener) pass the
    Kramers-Kronig check: their discrepancy (measured ~0.2 % and below) stays under 1 %, well
    under the 5 % default tolerance; no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", CausalityWarning)
        for freq in (np.logspace(1, 6, 41), np.linspace(100.0, F_TOP, 30)):
            t = sampled_table(ZenerModulus(25e6, 75e6, 6.217e-6), freq)
            assert t.kk_discrepancy < 0.01
        t = sampled_table(FractionalZenerModulus(25e6, 75e6, 1e-5, 0.5), np.logspace(1, 5, 30))
        assert t.kk_discrepancy < 0.01


def test_kk_check_warns_for_paper_linear_ramp():
    """The literal linear ramp of E' and E'' (the paper's tread, read literally) is not causal:
    E'' ~ f at low f needs E' - E'(0) ~ f^2, not ~ f. Measured misfit ~12 %; the warning says
    so."""
    freq = np.linspace(100.0, F_TOP, 30)
    storage, loss = ramp(freq)
    with pytest.warns(CausalityWarning, match=r"Kramers-Kronig.*misses the data by up to \d"):
        t = TableModulus(freq, storage, loss)
    assert t.kk_discrepancy > 0.08


def test_kk_tolerance_is_configurable():
    freq = np.linspace(100.0, F_TOP, 30)
    storage, loss = ramp(freq)
    cfg = ModulusConfig(
        model="table",
        table_frequency=tuple(freq),
        table_storage=tuple(storage),
        table_loss=tuple(loss),
        kk_tolerance=0.5,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", CausalityWarning)
        modulus_from_config(cfg)


def test_wlf_shift_direction_and_value():
    """a_T = 1 at Tref; 10 K above Tref with C1 = 8.86, C2 = 101.6 K:
    log10 a_T = -88.6/111.6 (hand value), a_T < 1, so the compound is softer (E' lower) at
    the same frequency; the shifted table equals the reference table at f a_T exactly."""
    assert wlf_shift(300.0, 300.0, 8.86, 101.6) == 1.0
    a_t = wlf_shift(303.15, 293.15, 8.86, 101.6)
    # abs=0 here and below: approx's absolute floor 1e-12 exceeds rel * value (measured 0)
    assert math.log10(a_t) == pytest.approx(-88.6 / 111.6, rel=1e-14, abs=0)
    freq = np.logspace(1, 6, 41)
    model = ZenerModulus(25e6, 75e6, 6.217e-6)
    ref = sampled_table(model, freq)
    hot = sampled_table(model, freq, temperature=303.15, reference_temperature=293.15)
    assert hot.shift == pytest.approx(a_t, rel=1e-15, abs=0)
    omega = 2 * np.pi * np.logspace(2, 5, 20)
    assert np.all(hot(omega).real < ref(omega).real)
    np.testing.assert_allclose(hot(omega), ref(omega * a_t), rtol=1e-14)
    # colder: stiffer
    cold = sampled_table(model, freq, temperature=283.15, reference_temperature=293.15)
    assert np.all(cold(omega).real > ref(omega).real)


def test_log_log_interpolation_exact_for_power_law():
    """Linear interpolation of log E against log f is exact for power laws E = c f^p (here
    p = 0.2 and 0.5; rtol 1e-12 for exp/log rounding)."""
    freq = np.logspace(1, 5, 9)
    t = TableModulus(freq, 1e6 * freq**0.2, 1e5 * freq**0.5, kk_tolerance=10.0)
    f = np.logspace(1.05, 4.95, 37)
    e = t(2 * np.pi * f)
    np.testing.assert_allclose(e.real, 1e6 * f**0.2, rtol=1e-12)
    np.testing.assert_allclose(e.imag, 1e5 * f**0.5, rtol=1e-12)


def test_extrapolation_policy_and_warning():
    """Above the table: E', E'' constant; below: E' constant, E'' linear to 0 at 0 Hz; a warning
    names the requested and the available range. E(0) = E'(f_min), real."""
    freq = np.array([100.0, 1e3, 1e4])
    t = TableModulus(freq, [30e6, 40e6, 50e6], [2e6, 8e6, 20e6], kk_tolerance=10.0)
    with pytest.warns(ModulusWarning, match=r"outside the data 100\.\.1e\+04 Hz"):
        e = t(2 * np.pi * np.array([1e5, 50.0]))
    assert e[0] == 50e6 + 20e6j
    assert e[1] == pytest.approx(30e6 + 1e6j, rel=1e-14)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ModulusWarning)
        assert t(np.array([0.0]))[0] == 30e6  # 0 Hz is the static value: no warning
        assert t.static == 30e6
        t(2 * np.pi * freq)  # the table's own end points: no warning


def test_table_file_formats(tmp_path):
    """A CSV with a header, a whitespace file with comments and a ';'-separated file with
    decimal commas and an extra column read to the same data."""
    freq = np.logspace(1, 5, 12)
    e = ZenerModulus(25e6, 75e6, 6.217e-6)(2 * np.pi * freq)
    csv = tmp_path / "master.csv"
    csv.write_text(
        "frequency_Hz,storage_Pa,loss_Pa\n"
        + "".join(
            f"{float(f)!r},{float(a)!r},{float(b)!r}\n"
            for f, a, b in zip(freq, e.real, e.imag, strict=True)
        )
    )
    txt = tmp_path / "master.txt"
    txt.write_text(
        "# DMA master curve, Tref = 20 C\n# f E' E''\n"
        + "".join(
            f"{float(f)!r}  {float(a)!r}\t{float(b)!r}  # ok\n"
            for f, a, b in zip(freq, e.real, e.imag, strict=True)
        )
    )
    semi = tmp_path / "master_de.csv"
    semi.write_text(
        "Frequenz;E';E'';tan d\n"
        + "".join(
            f"{float(f)!r};{float(a)!r};{float(b)!r};0,5\n".replace(".", ",")
            for f, a, b in zip(freq, e.real, e.imag, strict=True)
        )
    )
    np.testing.assert_array_equal(read_table(semi)[2], e.imag)
    f1, s1, l1 = read_table(csv)
    f2, s2, l2 = read_table(txt)
    np.testing.assert_array_equal(f1, freq)
    np.testing.assert_array_equal(s2, e.real)
    np.testing.assert_array_equal(l1, l2)
    # a relative table_file is taken from the config's folder when the config is read
    cfg = ModulusConfig(model="table", table_file="master.csv").resolve_paths(tmp_path)
    m = modulus_from_config(cfg)
    assert m.model == "table" and "master.csv" in m.describe()
    np.testing.assert_allclose(m(2 * np.pi * freq), e, rtol=1e-14)


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------


def table_cfg(freq, storage, loss, **kw):
    return ModulusConfig(
        model="table",
        table_frequency=tuple(freq),
        table_storage=tuple(storage),
        table_loss=tuple(loss),
        **kw,
    )


@pytest.mark.parametrize(
    ("freq", "storage", "loss", "match"),
    [
        ((10, 100, 1000), (1e6, 2e6, 3e6), (1e5, -2e5, 1e5), "negative loss"),
        ((10, 100, 100), (1e6, 2e6, 3e6), (1e5, 2e5, 1e5), "not strictly increasing"),
        ((10, 1000, 100), (1e6, 2e6, 3e6), (1e5, 2e5, 1e5), "not strictly increasing"),
        ((0, 100, 1000), (1e6, 2e6, 3e6), (1e5, 2e5, 1e5), "not positive"),
        ((10, 100), (1e6, 2e6), (1e5, 2e5), "at least 3"),
        ((10, 100, 1000), (1e6, 2e6), (1e5, 2e5, 1e5), "entries"),
        ((10, 100, 1000), (1e6, 0.0, 3e6), (1e5, 2e5, 1e5), "storage modulus"),
    ],
)
def test_bad_inline_tables(freq, storage, loss, match):
    with pytest.raises(ConfigError, match=match) as info:
        modulus_from_config(table_cfg(freq, storage, loss))
    assert info.value.fix  # every error carries a fix
    assert "[tread.modulus]" in str(info.value)


def test_bad_table_files(tmp_path):
    with pytest.raises(InputError, match="not found") as info:
        modulus_from_config(ModulusConfig(model="table", table_file=str(tmp_path / "absent.csv")))
    assert "absent.csv" in str(info.value) and info.value.fix
    bad = tmp_path / "bad.csv"
    bad.write_text("f,E1,E2\n10,1e6,1e5\n100,abc,1e5\n1000,3e6,1e5\n")
    with pytest.raises(InputError, match=r"bad\.csv, line 3"):
        modulus_from_config(ModulusConfig(model="table", table_file=str(bad)))
    short = tmp_path / "short.csv"
    short.write_text("10 1e6\n100 2e6\n1000 3e6\n")
    with pytest.raises(InputError, match="need 3"):
        read_table(short)
    empty = tmp_path / "empty.csv"
    empty.write_text("frequency, storage, loss\n")
    with pytest.raises(InputError, match="no numeric data"):
        read_table(empty)
    binary = tmp_path / "scan.bin"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(InputError, match="cannot be read as text"):
        read_table(binary)
    neg = tmp_path / "neg.csv"
    neg.write_text("10 1e6 1e5\n100 2e6 -1e5\n1000 3e6 1e5\n")
    with pytest.raises(InputError, match=r"neg\.csv.*negative loss"):
        modulus_from_config(ModulusConfig(model="table", table_file=str(neg)))


def test_bad_config_combinations():
    with pytest.raises(ConfigError, match="both table_file"):
        modulus_from_config(
            ModulusConfig(
                model="table",
                table_file="x.csv",
                table_frequency=(1.0, 2.0, 3.0),
                table_storage=(1.0, 2.0, 3.0),
                table_loss=(0.0, 0.0, 0.0),
            )
        )
    with pytest.raises(ConfigError, match="WLF"):
        modulus_from_config(
            table_cfg(
                (10, 100, 1000),
                (1e6, 2e6, 3e6),
                (1e5, 2e5, 1e5),
                temperature=150.0,
                reference_temperature=293.15,
                kk_tolerance=10.0,
            )
        )
    # config-level checks (tyreroad.config machinery) give TyreroadErrors as well
    with pytest.raises(TyreroadError, match="table_loss"):
        ModulusConfig.from_dict({"model": "table", "table_loss": [-1.0, 0.0, 1.0]})


def test_prony_fit_representation_is_causal():
    """table_representation = 'prony_fit' uses the non-negative Prony series of the KK check:
    within the measured misfit (< 1 %) of a Zener-sampled table over the data, and causal and
    passive everywhere (E'' >= 0, E' non-decreasing from 0 to 1e7 Hz), even for the
    non-causal ramp; its WLF shift moves every relaxation time by a_T (rtol 1e-13)."""
    freq = np.logspace(1, 6, 41)
    zener = ZenerModulus(25e6, 75e6, 6.217e-6)
    t = sampled_table(zener, freq, representation="prony_fit")
    omega = 2 * np.pi * freq
    assert np.max(np.abs(t(omega) / zener(omega) - 1)) < 0.01
    assert t.static == pytest.approx(25e6, rel=0.01)
    storage, loss = ramp(np.linspace(100.0, F_TOP, 30))
    with pytest.warns(CausalityWarning):
        r = TableModulus(np.linspace(100.0, F_TOP, 30), storage, loss, representation="prony_fit")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModulusWarning)
        for m in (t, r):
            e = m(OMEGA_ALL)
            assert np.all(e.imag >= 0)
            assert np.all(np.diff(e.real) >= -1e-9 * e.real[1:])
            assert e[0] == m.static
        hot = sampled_table(zener, freq, representation="prony_fit", temperature=303.15)
        w = 2 * np.pi * np.logspace(2, 5, 20)
        np.testing.assert_allclose(hot(w), t(w * hot.shift), rtol=1e-13)
    cfg = ModulusConfig(
        model="table",
        table_frequency=tuple(freq),
        table_storage=tuple(zener(omega).real),
        table_loss=tuple(zener(omega).imag),
        table_representation="prony_fit",
    )
    assert "prony_fit" in modulus_from_config(cfg).describe()
