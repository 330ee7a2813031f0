"""The dataset schemas (tyreroad.schema) against the real writers, the readers, inspect and the
README: the declaration is the one truth, so each of them must agree with it exactly."""

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from tyreroad.contact.config import ContactConfig, RoadConfig, SpringsConfig
from tyreroad.contact.interface.springs import compute_springs, read_springs
from tyreroad.contact.road.readers import road_dataarray
from tyreroad.contact.solver.dataset import compute_contact, read_contact
from tyreroad.errors import DatasetError
from tyreroad.ncio import var_attrs, write_dataset
from tyreroad.pipeline import docs
from tyreroad.pipeline.inspect import describe
from tyreroad.schema import COMMON_ATTRIBUTES, CONTACT, GREENS, SCHEMAS, SPRINGS, schema_of
from tyreroad.tread_model.config import GreensConfig, GridConfig, TreadConfig
from tyreroad.tread_model.greens import compute_greens, read_greens

README = Path(__file__).resolve().parents[1] / "README.md"
GRID = GridConfig(element_size=2e-3, elements=(3, 3))


@pytest.fixture(scope="module")
def datasets(tmp_path_factory):
    """greens.nc, springs.nc and contact.nc of the real stages on a 3 x 3 window (seconds)."""
    folder = tmp_path_factory.mktemp("schema")
    greens = compute_greens(TreadConfig(), GRID, GreensConfig(samples=64))
    rng = np.random.default_rng(3)
    road = road_dataarray(5e-5 * rng.standard_normal((80, 80)), 1e-4)  # 20 samples per element
    road.attrs["sha256"] = "0" * 64
    springs = compute_springs(road, RoadConfig(), GRID, TreadConfig(), SpringsConfig())
    contact = compute_contact(greens, springs, ContactConfig(approach_steps=4, max_approach=5e-5))
    out = {}
    for name, ds in (("greens", greens), ("springs", springs), ("contact", contact)):
        out[name] = write_dataset(ds, folder / SCHEMAS[name].file)
    return out


READERS = {"greens": read_greens, "springs": read_springs, "contact": read_contact}


@pytest.mark.parametrize("kind", ["greens", "springs", "contact"])
def test_real_writers_write_exactly_the_schema(datasets, kind):
    schema = SCHEMAS[kind]
    ds = READERS[kind](datasets[kind])
    assert schema.undeclared(ds) == []
    # every declared variable is written by the real stage (the static method has no 'time')
    absent = {v.name for v in schema.variables if v.name not in ds.variables}
    assert absent == ({"time"} if kind == "contact" else set())
    for var in schema.variables:
        if var.name in ds.variables:
            assert ds[var.name].dims == var.dims, var.name
            assert ds[var.name].attrs["units"] == var.units, var.name
            assert ds[var.name].attrs["long_name"] == var.long_name, var.name
    declared = {a.name for a in COMMON_ATTRIBUTES + schema.attributes}
    # CF boilerplate written by every dataset besides the declared attributes
    assert set(ds.attrs) - declared <= {"Conventions", "title"}
    assert {a.name for a in schema.attributes} <= set(ds.attrs)


def _rewrite(path: Path, tmp_path: Path, change) -> Path:
    ds = xr.open_dataset(path).load()
    ds = change(ds)
    out = tmp_path / path.name
    ds.to_netcdf(out)
    return out


@pytest.mark.parametrize("kind", ["greens", "springs", "contact"])
def test_readers_refuse_what_the_schema_forbids(datasets, kind, tmp_path):
    schema = SCHEMAS[kind]
    read = READERS[kind]
    required = [v for v in schema.variables if v.required and not v.coordinate]
    first = required[-1]
    dropped = _rewrite(datasets[kind], tmp_path, lambda ds: ds.drop_vars(first.name))
    with pytest.raises(DatasetError, match=f"lacks {first.name}"):
        read(dropped)

    def wrong_units(ds):
        ds[first.name].attrs["units"] = "mm"
        return ds

    with pytest.raises(DatasetError, match=f"{first.name} has units 'mm'"):
        read(_rewrite(datasets[kind], tmp_path, wrong_units))
    if len(first.dims) > 1:

        def transposed(ds):
            ds[first.name] = ds[first.name].transpose(*reversed(first.dims))
            return ds

        with pytest.raises(DatasetError, match=f"{first.name} has dims"):
            read(_rewrite(datasets[kind], tmp_path, transposed))
    attr = schema.required_attributes[0]

    def no_attr(ds):
        del ds.attrs[attr]
        return ds

    with pytest.raises(DatasetError, match=f"lacks the attributes {attr}"):
        read(_rewrite(datasets[kind], tmp_path, no_attr))


def test_inspect_reports_the_schema_check(datasets, tmp_path):
    assert "schema   ok (springs.nc" in describe(datasets["springs"])
    damaged = _rewrite(datasets["springs"], tmp_path, lambda ds: ds.drop_vars("law_area"))
    text = describe(damaged)
    assert "schema   NOT a valid springs.nc: springs dataset lacks law_area" in text

    def extra(ds):
        ds["note"] = ("x", np.zeros(ds.sizes["x"]), var_attrs("1", "a newer writer's variable"))
        return ds

    assert "not in the schema: note" in describe(_rewrite(datasets["contact"], tmp_path, extra))


def test_schema_lookup_and_declarations():
    assert schema_of("greens") is GREENS and schema_of("out/springs.nc") is SPRINGS
    assert schema_of(Path("contact.nc")) is CONTACT
    with pytest.raises(KeyError):
        schema_of("no_such_kind.nc")
    for schema in SCHEMAS.values():
        for var in schema.variables:  # a coordinate is indexed by itself
            assert not var.coordinate or var.dims == (var.name,), var.name
    # what the static solver reads from greens.nc, and nothing more, is required of another
    # tread model; g and time are required unless the file says static_only = 1 (read_greens;
    # tests/test_elastic_tread.py), and time stepping refuses a file without them
    assert GREENS.required_variables == ("g_static", "offset_y", "offset_x")


def test_readme_generated_sections_are_current():
    text = README.read_text()
    assert docs.DATASET_START in text and docs.START in text
    assert docs.updated(text) == text, (
        "the README's generated config/dataset reference is stale: run "
        "'python -m tyreroad.pipeline.docs --update README.md'"
    )


def test_contact_stage_runs_blas_on_the_configured_threads(monkeypatch):
    # the contact stage's dense solves run inside tyreroad.threads.pinned: the BLAS pools hold
    # TYREROAD_BLAS_THREADS threads while it runs (2 here, where the suite starts BLAS on one
    # thread, so an unpinned stage would see 1), whatever the process started with
    from threadpoolctl import threadpool_info

    import tyreroad.contact.solver.dataset as dataset

    seen = []
    solve = dataset.run_static

    def recording(*args, **kwargs):
        seen.extend(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")
        return solve(*args, **kwargs)

    monkeypatch.setattr(dataset, "run_static", recording)
    monkeypatch.setenv("TYREROAD_BLAS_THREADS", "2")
    greens = compute_greens(TreadConfig(), GRID, GreensConfig(samples=64))
    rng = np.random.default_rng(3)
    road = road_dataarray(5e-5 * rng.standard_normal((80, 80)), 1e-4)
    road.attrs["sha256"] = "0" * 64
    springs = compute_springs(road, RoadConfig(), GRID, TreadConfig(), SpringsConfig())
    compute_contact(greens, springs, ContactConfig(approach_steps=4, max_approach=5e-5))
    assert seen and set(seen) == {2}
