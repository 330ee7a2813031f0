"""Small stand-in stages for the pipeline tests, plus checks that they keep the dataset schema.

The real stages take seconds; these take milliseconds and can be made slow (to be killed mid-stage)
or made to fail, which is what the cache/rerun/kill tests need. They build tiny datasets with the
names and attributes of the real datasets, so the cache, figures and inspect code run on real
netCDF files. Calls are counted in ``CALLS`` (per process) and, when ``$TYREROAD_FAKE_LOG`` names a
file, appended there (one line per executed stage), which is how a test sees what a subprocess or a
dask worker executed.
"""

from __future__ import annotations

import os
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import xarray as xr

from tyreroad.errors import SolverError
from tyreroad.ncio import global_attrs, sha256_file, write_dataset
from tyreroad.pipeline.config import Config
from tyreroad.pipeline.stages import REGISTRY, modulus_table_hash
from tyreroad.schema import CONTACT, GREENS, ROLLING, SCHEMAS, SPRINGS
from tyreroad.tread_model.love import rectangle_displacement

CALLS: Counter = Counter()


def _record(stage: str) -> None:
    CALLS[stage] += 1
    log = os.environ.get("TYREROAD_FAKE_LOG")
    if log:
        with open(log, "a") as fh:
            fh.write(stage + "\n")
    marker = os.environ.get("TYREROAD_FAKE_STARTED")
    if marker:
        Path(marker).write_text(stage)
    if os.environ.get("TYREROAD_FAKE_SLEEP_STAGE") == stage:
        time.sleep(float(os.environ.get("TYREROAD_FAKE_SLEEP", "60")))


def fake_greens(cfg: Config, progress=None) -> xr.Dataset:
    """Half-space static compliance (Love) with an exponential creep in time."""
    _record("greens")
    a, (nx, ny) = cfg.grid.element_size, cfg.grid.elements
    fs, ng = cfg.greens.sampling_frequency, cfg.greens.samples
    ox = a * np.arange(-(nx - 1), nx)
    oy = a * np.arange(-(ny - 1), ny)
    e0, nu = cfg.tread.modulus.relaxed, cfg.tread.poisson_ratio
    static = rectangle_displacement(ox[None, :], oy[:, None], a, a, e0, nu)
    dt, tau = 1.0 / fs, 8.0 / fs
    t = dt * np.arange(ng + 1)
    step = 1.0 - np.exp(-t / tau)  # s(0) = 0: causal
    weights = np.diff(step) / dt  # g[j] dt = s((j+1)dt) - s(j dt)
    g = weights[:, None, None] * static[None] / step[-1]
    freq = np.linspace(0.0, fs / 2, 9)
    ds = xr.Dataset(
        {
            "g": GREENS.variable("g", g),
            "g_static": GREENS.variable("g_static", static),
            "storage_modulus": GREENS.variable("storage_modulus", np.full(9, e0)),
            "loss_modulus": GREENS.variable("loss_modulus", np.zeros(9)),
        },
        coords={
            "time": GREENS.variable("time", dt * np.arange(1, ng + 1)),
            "offset_y": GREENS.variable("offset_y", oy),
            "offset_x": GREENS.variable("offset_x", ox),
            "frequency": GREENS.variable("frequency", freq),
        },
    )
    ds.attrs = global_attrs("greens", cfg.section_toml("tread", "grid", "greens"))
    ds.attrs.update(
        element_size=a,
        sampling_frequency=fs,
        thickness=cfg.tread.thickness,
        poisson_ratio=nu,
        density=cfg.tread.density,
        base=cfg.tread.base,
        youngs_modulus_static=e0,
        modulus_model="constant",
    )
    return ds


def _fake_heights(cfg: Config) -> np.ndarray:
    """Element peak heights of a seeded pseudo-road depending on the origin (and road file)."""
    nx, ny = cfg.grid.elements
    seed = int(1e6 * abs(cfg.road.origin[0]) + 1e3 * abs(cfg.road.origin[1]))
    if cfg.road.file:
        seed += int(sha256_file(cfg.resolve(cfg.road.file))[:6], 16)
    rng = np.random.default_rng(seed)
    return 1e-4 * rng.random((ny, nx))


def fake_springs(cfg: Config, progress=None) -> xr.Dataset:
    """Hertz-like laws F = c zeta^1.5 per element, saturating at z_max - z_min."""
    _record("springs")
    a, (nx, ny) = cfg.grid.element_size, cfg.grid.elements
    zmax = _fake_heights(cfg)
    zmin = zmax - 2e-4
    s = np.linspace(0.0, 1.0, 16)
    comp = (zmax - zmin)[..., None] * s
    c = 1e9 * a
    x = cfg.road.origin[0] + a * (np.arange(nx) + 0.5)
    y = cfg.road.origin[1] + a * (np.arange(ny) + 0.5)
    ds = xr.Dataset(
        {
            "z_max": SPRINGS.variable("z_max", zmax),
            "z_min": SPRINGS.variable("z_min", zmin),
            "law_compression": SPRINGS.variable("law_compression", comp),
            "law_force": SPRINGS.variable("law_force", c * comp**1.5),
            "law_stiffness": SPRINGS.variable("law_stiffness", 1.5 * c * comp**0.5),
            "law_area": SPRINGS.variable(
                "law_area", a * a * np.broadcast_to(s**2, comp.shape).copy()
            ),
        },
        coords={
            "x": SPRINGS.variable("x", x),
            "y": SPRINGS.variable("y", y),
        },
    )
    inputs = {"road": sha256_file(cfg.resolve(cfg.road.file))} if cfg.road.file else {}
    ds.attrs = global_attrs("springs", cfg.section_toml("tread", "grid", "road", "springs"), inputs)
    ds.attrs.update(
        element_size=a,
        thickness=cfg.tread.thickness,
        poisson_ratio=cfg.tread.poisson_ratio,
        base=cfg.tread.base,
        youngs_modulus=cfg.tread.modulus.relaxed,
        representation=cfg.springs.representation,
        nx=nx,
        ny=ny,
    )
    return ds


def fake_contact(greens: xr.Dataset, springs: xr.Dataset, cfg: Config, progress=None):
    """Uncoupled springs (a Winkler bed) pressed by a rigid flat: cheap and deterministic."""
    _record("contact")
    if os.environ.get("TYREROAD_FAKE_FAIL") == f"{cfg.road.origin[0]:g}":
        raise SolverError("fake solver failure", "this case is made to fail by the test")
    c = cfg.contact
    delta = np.linspace(0.0, c.max_approach, c.approach_steps + 1)
    zmax = springs["z_max"].values
    gap = zmax.max() - zmax
    comp = np.clip(delta[:, None, None] - gap[None], 0.0, None)
    cap = (springs["z_max"] - springs["z_min"]).values
    coeff = springs["law_force"].values[..., -1] / cap**1.5
    force = coeff * np.minimum(comp, cap) ** 1.5
    total = force.sum(axis=(1, 2))
    ds = xr.Dataset(
        {
            "approach": CONTACT.variable("approach", delta),
            "total_force": CONTACT.variable("total_force", total),
            "contact_stiffness": CONTACT.variable("contact_stiffness", np.gradient(total, delta)),
            "active_elements": CONTACT.variable("active_elements", (force > 0).sum(axis=(1, 2))),
            "element_force": CONTACT.variable("element_force", force),
            "compression": CONTACT.variable("compression", comp),
        },
        coords={
            "step": CONTACT.variable("step", np.arange(delta.size)),
            "x": CONTACT.variable("x", springs["x"].values),
            "y": CONTACT.variable("y", springs["y"].values),
        },
    )
    ds.attrs = global_attrs("contact", cfg.section_toml("contact"))
    ds.attrs["formulation"] = c.formulation
    return ds


def fake_rolling(greens: xr.Dataset, springs: xr.Dataset | None, cfg: Config, progress=None):
    """A wheel at constant load settling exponentially into a Winkler bed, 16 steps, with a
    resistance proportional to the speed: cheap, deterministic, a different result per speed."""
    _record("rolling")
    w = cfg.rolling
    dt = 1.0 / cfg.greens.sampling_frequency
    t = dt * np.arange(16)
    load = w.load if w.load is not None else 10.0
    force = np.full(t.size, load)
    resistance = 1e-4 * w.speed * force
    ny, nx = (springs.sizes["y"], springs.sizes["x"]) if springs is not None else (2, 2)
    a = cfg.grid.element_size
    ds = xr.Dataset(
        {
            "wheel_position": ROLLING.variable("wheel_position", w.start + w.speed * t),
            "approach": ROLLING.variable("approach", 1e-4 * (1.0 - np.exp(-t / (2 * dt)))),
            "total_force": ROLLING.variable("total_force", force),
            "resistance_force": ROLLING.variable("resistance_force", resistance),
            "input_power": ROLLING.variable("input_power", w.speed * resistance),
            "active_elements": ROLLING.variable("active_elements", np.full(t.size, 4, np.int32)),
            "element_force": ROLLING.variable("element_force", np.zeros((1, ny, nx))),
        },
        coords={
            "time": ROLLING.variable("time", t),
            "x": ROLLING.variable("x", a * (np.arange(nx) - nx // 2)),
            "y": ROLLING.variable("y", a * (np.arange(ny) - ny // 2)),
        },
    )
    ds.attrs = global_attrs("rolling", cfg.section_toml("rolling"))
    ds.attrs.update(
        rolling_resistance_coefficient=1e-4 * w.speed,
        steady_state_time=float(t[8]),
        speed=w.speed,
        radius=w.radius,
        crown_radius=w.crown_radius,
        formulation=cfg.contact.formulation,
        time_step=dt,
    )
    return ds


def fake_road_hashes(cfg: Config) -> dict[str, str]:
    return {"road": sha256_file(cfg.resolve(cfg.road.file))} if cfg.road.file else {}


# A tiny config for the stand-in stages (4 x 4 elements, 32 samples, a two-line road file).
TINY_CONFIG = """
[grid]
element_size = 0.002
elements = [4, 4]
[greens]
samples = 32
[road]
file = "road.txt"
[contact]
approach_steps = 10
"""


def _springs_figures_without_road(ds: xr.Dataset, out_dir: Path, config=None) -> list[Path]:
    # The fake springs do not come from the config's road: the window figure draws no scan.
    return REGISTRY["springs"].figures(ds, out_dir, None)


#: The real registry with each stage's computation replaced by a stand-in; sections, keys,
#: upstream wiring, notes, the CLI and the readers are the real ones (the stand-ins' datasets are
#: built from the schemas, so the real readers accept them).
FAKE_STAGES = (
    REGISTRY.replace("greens", compute=fake_greens)
    .replace(
        "springs",
        compute=fake_springs,
        hashes=(modulus_table_hash, fake_road_hashes),
        figures=_springs_figures_without_road,
    )
    .replace("contact", compute=fake_contact)
    .replace("rolling", compute=fake_rolling, figures=None)
)


def main(argv: list[str]) -> None:
    """``python test_pipeline_fakes.py CONFIG OUT CACHE``: a run with the fakes (for kill tests)."""
    from tyreroad.pipeline.config import load_config
    from tyreroad.pipeline.run import run_pipeline

    config_path, out, cache = argv
    run_pipeline(load_config(config_path), out, cache, figures=False, stages=FAKE_STAGES)


# --- the fakes themselves must keep the schema, or the tests built on them prove nothing ------
def test_fake_datasets_follow_the_schema(tmp_path):
    from tyreroad.contact.config import RollingConfig
    from tyreroad.contact.interface.springs import read_springs
    from tyreroad.contact.solver.dataset import check_compatible, read_contact
    from tyreroad.contact.solver.rolling_io import read_rolling
    from tyreroad.tread_model.greens import read_greens

    cfg = Config()
    g = fake_greens(cfg)
    s = fake_springs(cfg)
    c = fake_contact(g, s, cfg)
    r = fake_rolling(g, s, Config(rolling=RollingConfig()))
    readers = {
        "greens": read_greens,
        "springs": read_springs,
        "contact": read_contact,
        "rolling": read_rolling,
    }
    for kind, ds in (("greens", g), ("springs", s), ("contact", c), ("rolling", r)):
        write_dataset(ds, tmp_path / f"{kind}.nc")  # raises on missing units/long_name
        # the real readers check variables, dims, units and attributes against the schema
        back = readers[kind](tmp_path / f"{kind}.nc")
        assert back.attrs["tyreroad_kind"] == kind
        # a fake may write less than the real stage, but nothing the schema does not declare
        assert SCHEMAS[kind].undeclared(back) == []
    # the contact solver would accept the fake pair: same elements and tread, offsets that fit
    check_compatible(g, s)
    # dt * sum_j g[j] is the static compliance once the response has decayed (0-based g);
    # the creep has decayed to exp(-256/8) ~ 1e-14 of the step at the end of the record.
    dt = 1.0 / cfg.greens.sampling_frequency
    np.testing.assert_allclose(dt * g["g"].sum("time"), g["g_static"], rtol=1e-12)


if __name__ == "__main__":
    main(sys.argv[1:])
