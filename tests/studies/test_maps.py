"""Two-parameter response maps: physics of the divergence boundary, executors, bad input (the command:
tests/commands)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.flutter import flutter_point
from flutter_ros.studies.maps import REGIMES, MapError, MapSettings, ResponseMap, response_map

QUICK = MapSettings(duration=60.0, dt=0.025, chunk_size=4)


@pytest.fixture(scope="module")
def small_map():
    v_flutter = flutter_point(AeroelasticSystem(FinConfig())).speed
    speeds = np.array([0.4, 0.7, 0.9, 1.1, 1.3]) * v_flutter
    values = np.array([0.0, 0.002, 0.005])
    return response_map(FinConfig(), speeds, "initial.alpha", values, settings=QUICK, workers=1), v_flutter


def test_divergent_exactly_above_the_linear_flutter_speed(small_map):
    """Outside the band the fin is the linear system: above V_F every start diverges, below none does."""
    response, v_flutter = small_map
    np.testing.assert_allclose(response.flutter_speed, v_flutter, rtol=1e-12)
    above = response.speeds > v_flutter
    assert np.all(response.regime[:, above] == REGIMES.index("divergent"))
    assert not np.any(response.diverged[:, ~above])
    assert response.regime.shape == (3, 5)


def test_the_map_carries_its_configuration_and_reads_back_from_json(small_map, tmp_path):
    response, _ = small_map
    assert response.config == FinConfig() and response.settings["chunk_size"] == QUICK.chunk_size
    assert response.parameter_units == "rad"
    noted = replace(response, metadata={"note": "kept"})  # anything else about the map goes with it
    noted.to_json(tmp_path / "map.json")
    back = ResponseMap.from_json(tmp_path / "map.json")
    assert back.as_rows() == response.as_rows() and back.json_text() == noted.json_text()
    assert back.config == response.config and back.metadata == {"note": "kept"}
    np.testing.assert_array_equal(back.lyapunov, response.lyapunov)


def test_wing_position_moves_the_flutter_boundary() -> None:
    """With the fin's mass held (not re-identified from a target flutter speed at each wing position)."""
    base = FinConfig().replace_dotted(**{"mass.model": "in_vacuo_frequencies"})
    values = np.array([0.70, 0.75, 0.80])
    response = response_map(base, [30.0], "wing.x_leading", values, settings=QUICK, workers=1)
    expected = [flutter_point(AeroelasticSystem(base.replace_dotted(**{"wing.x_leading": v}))).speed
                for v in values]
    np.testing.assert_allclose(response.flutter_speed, expected, rtol=1e-12)
    assert len(set(np.round(expected, 6))) == 3


def test_local_pool_and_dask_local_cluster_give_identical_maps(small_map):
    response, _ = small_map
    pooled = response_map(FinConfig(), response.speeds, "initial.alpha", response.values, settings=QUICK, workers=2)
    assert pooled.as_rows() == response.as_rows()
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None)
    with cluster, distributed.Client(cluster) as client:
        on_dask = response_map(FinConfig(), response.speeds, "initial.alpha", response.values, settings=QUICK,
                               client=client)
    assert on_dask.as_rows() == response.as_rows()


@pytest.mark.parametrize(("speeds", "parameter", "values", "message"), [
    ([], "initial.alpha", [0.0], "speed axis is empty"),
    ([10.0, 20.0], "initial.alpha", [], "initial.alpha axis is empty"),
    ([10.0, 10.0], "initial.alpha", [0.0], "repeats values: [10.0]"),
    ([10.0, 30.0, 20.0], "initial.alpha", [0.0], "monotonic"),
    ([10.0, -1.0], "initial.alpha", [0.0], "speeds must be >= 0"),
    ([10.0], "speed", [1.0], "first axis"),
    ([10.0], "wing.no_such", [1.0], "unknown configuration parameter"),
    ([10.0], "freeplay.dof", [1.0], "cannot be mapped"),
    ([10.0], "wing.hinge_fraction", [-0.2, 0.5, 1.5], "2 of 3 values make the configuration invalid"),
])
def test_bad_requests_are_refused_before_any_work(speeds, parameter, values, message) -> None:
    with pytest.raises(MapError) as info:
        response_map(FinConfig(), speeds, parameter, values, settings=QUICK, workers=1)
    assert message in str(info.value)


def test_invalid_values_are_all_named() -> None:
    with pytest.raises(MapError) as info:
        response_map(FinConfig(), [10.0], "wing.hinge_fraction", [-0.2, 0.5, 1.5], settings=QUICK, workers=1)
    assert "1.5" in str(info.value) and "-0.2" in str(info.value)


def test_bad_settings_are_refused() -> None:
    with pytest.raises(MapError):
        MapSettings(duration=1.0, dt=0.1)
    with pytest.raises(MapError):
        MapSettings(chaos_exponent=0.0)


def test_the_exact_method_gives_the_compiled_maps_cells() -> None:
    """``MapSettings.method="exact"`` (a batch of exact steppers, the compiled kernels' reference): the same
    regimes and switch counts on a small grid around the flutter speed; an unknown method is refused."""
    v_flutter = flutter_point(AeroelasticSystem(FinConfig())).speed
    speeds = np.array([0.3, 0.6, 1.1]) * v_flutter
    values = np.array([0.0, 0.003])
    settings = MapSettings(duration=20.0, dt=0.025, chunk_size=3)
    maps = {method: response_map(FinConfig(), speeds, "initial.alpha", values, workers=1,
                                 settings=MapSettings(duration=20.0, dt=0.025, chunk_size=3, method=method))
            for method in ("compiled", "exact")}
    np.testing.assert_array_equal(maps["exact"].regime, maps["compiled"].regime)
    np.testing.assert_array_equal(maps["exact"].switch_count, maps["compiled"].switch_count)
    assert settings.method == "compiled"
    with pytest.raises(MapError, match="method"):
        MapSettings(method="rk4")
