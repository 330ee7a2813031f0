"""The Tread object (tyreroad.tread_model.tread): E*, the layer compliance and its limits, the
bases and their checks, and that it is the one place these are computed."""

import io
import re
import tokenize
from pathlib import Path

import numpy as np
import pytest

from tyreroad.contact.interface import punch
from tyreroad.tread_model.config import ModulusConfig, TreadConfig
from tyreroad.tread_model.layer import surface_compliance
from tyreroad.tread_model.tread import BASES, Tread

ROOT = Path(__file__).resolve().parents[1]
E0, NU, H = 25e6, 0.48, 0.01


def paper_tread(base: str = "bonded", nu: float = NU) -> Tread:
    return Tread.from_config(TreadConfig(poisson_ratio=nu, base=base))


def test_from_config_carries_the_section():
    tread = Tread.from_config(TreadConfig(thickness=0.008, poisson_ratio=0.49, base="sliding"))
    assert (tread.thickness, tread.poisson_ratio, tread.base) == (0.008, 0.49, "sliding")
    assert tread.static_modulus == E0 and tread.table_file is None
    # the paper's Zener tread: 75 MPa unrelaxed, so E -> 75 MPa far above 1/(2 pi tau) ~ 26 kHz;
    # at 1e9 rad/s the remainder is 50 MPa / (omega tau)^2 ~ 2e-6 relative
    assert abs(tread.youngs_modulus(np.array([1e9]))[0]) == pytest.approx(75e6, rel=1e-5)
    constant = Tread.from_config(TreadConfig(modulus=ModulusConfig(model="constant")))
    assert constant.youngs_modulus(np.array([1e3]))[0] == E0


def test_plane_strain_modulus():
    tread = paper_tread()
    assert tread.plane_strain_modulus() == E0 / (1.0 - NU**2)
    e = np.array([1e6 + 2e5j, 5e7])
    np.testing.assert_array_equal(tread.plane_strain_modulus(e), e / (1.0 - NU**2))


@pytest.mark.parametrize("base", BASES)
def test_static_compliance_limits(base):
    tread = paper_tread(base)
    e_star = tread.plane_strain_modulus()
    # k h = 40: the layer's correction ~ e^{-2kh} ~ 1e-35, below double precision
    k_far = 40.0 / H
    assert tread.static_compliance(k_far) * e_star * k_far / 2 == pytest.approx(1.0, rel=1e-14)
    if base == "halfspace":
        assert tread.constrained_compliance() == np.inf
        return
    # k h = 1e-4: the next term of the series is ~ (kh)^2 = 1e-8 relative
    k_near = 1e-4 / H
    limit = tread.constrained_compliance()
    assert tread.static_compliance(k_near) == pytest.approx(limit, rel=1e-6)
    if base == "bonded":
        assert limit == pytest.approx(H * (1 + NU) * (1 - 2 * NU) / (E0 * (1 - NU)), rel=1e-14)
    else:
        assert limit == pytest.approx(H / e_star, rel=1e-14)


@pytest.mark.parametrize("base", BASES)
def test_compliance_is_the_dynamic_layer_and_static_at_rest(base):
    tread = paper_tread(base)
    k = np.geomspace(10.0, 1e4, 7)
    e = complex(tread.youngs_modulus(np.array([2e3]))[0])
    np.testing.assert_array_equal(
        tread.compliance(k, 2e3, e),
        surface_compliance(k, 2e3, H, e, NU, tread.density, base),
    )
    np.testing.assert_array_equal(tread.compliance(k, 0.0, E0), tread.static_compliance(k))
    # continuity at rest: at omega = 1e-5 rad/s the Zener loss factor is ~2 omega tau ~ 1e-10 and
    # the inertial correction ~ (omega / omega_1)^2 ~ 1e-20, both below the 1e-9 tolerance
    e_slow = complex(tread.youngs_modulus(np.array([1e-5]))[0])
    np.testing.assert_allclose(
        tread.compliance(k, 1e-5, e_slow), tread.static_compliance(k), rtol=1e-9
    )


def test_resonance_and_wave_speed():
    bonded, sliding = paper_tread("bonded"), paper_tread("sliding")
    c_s = np.sqrt(E0 / (2 * (1 + NU)) / 1100.0)
    assert bonded.shear_speed() == pytest.approx(c_s, rel=1e-15)
    assert bonded.first_resonance() == pytest.approx(c_s / (4 * H), rel=1e-15)
    assert sliding.first_resonance() == pytest.approx(c_s / (2 * H), rel=1e-15)
    assert paper_tread("halfspace").first_resonance() is None


def test_punch_uses_the_same_plane_strain_modulus():
    tread = paper_tread()
    # a/h = 1e-6: kappa - 1 ~ a/h, so 1e-5 bounds it
    a = 1e-8
    k = punch.stiffness(a, H, tread.static_modulus, NU, tread.base)
    assert k == pytest.approx(2 * tread.plane_strain_modulus() * a, rel=1e-5)


def test_bad_parameters_are_refused():
    modulus = paper_tread().modulus
    with pytest.raises(ValueError, match="base must be one of"):
        Tread(H, NU, 1100.0, "glued", modulus)
    with pytest.raises(ValueError, match="poisson_ratio"):
        Tread(H, 0.6, 1100.0, "bonded", modulus)
    with pytest.raises(ValueError, match="must be > 0"):
        Tread(-H, NU, 1100.0, "bonded", modulus)


def _code_text(path: Path) -> str:
    """The code of a module without its comments and strings (docstrings state the formula)."""
    tokens = tokenize.generate_tokens(io.StringIO(path.read_text()).readline)
    skip = (tokenize.COMMENT, tokenize.STRING, tokenize.NL, tokenize.NEWLINE)
    return " ".join(t.string for t in tokens if t.type not in skip)


def test_plane_strain_modulus_is_written_once():
    """E / (1 - nu^2) lives in tread_model/layer.py only; every other module calls it."""
    # 1 - nu**2, 1.0 - self.poisson_ratio ** 2, 1 - float(nu) ** 2; not (1 - nu) ** 2
    pattern = re.compile(
        r"1(\.0)?\s*-\s*(\w+\s*\(\s*)?(?:\w+\s*\.\s*)*\w*(nu|poisson_ratio)\w*\s*(?(2)\)\s*)"
        r"\*\*\s*2"
    )
    found = [
        str(path.relative_to(ROOT))
        for folder in ("tyreroad", "tread_model", "contact", "pipeline")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if pattern.search(_code_text(path))
    ]
    assert found == ["tread_model/layer.py"]
