import json
import math

import numpy as np
import pytest

from walktune.errors import InvalidGainsError
from walktune.gains import GAIN_NAMES, LOWER_BOUNDS, N_GAINS, UPPER_BOUNDS, Gains


def test_paper_order_and_table_one_bounds():
    assert N_GAINS == 14
    assert GAIN_NAMES[:7] == ("w_force", "w_force_rate_xy", "w_force_rate_z", "w_linear_momentum_xy",
                              "w_linear_momentum_z", "w_angular_momentum", "w_contact_position")
    assert GAIN_NAMES[7:9] == ("k_zmp", "k_com")
    np.testing.assert_array_equal(LOWER_BOUNDS, [10, 10, 10, 2, 80, 10, 10, 0.5, 3.5, 2.5, 1, 1, 1, 1])
    np.testing.assert_array_equal(UPPER_BOUNDS, [150, 150, 150, 50, 140, 150, 150, 1.0, 5.0, 5, 10, 5, 5, 10])


def test_vector_round_trip():
    gains = Gains.random(7)
    assert Gains.from_vector(gains.to_vector()) == gains
    np.testing.assert_allclose(Gains.from_normalised(gains.to_normalised()).to_vector(), gains.to_vector())


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_file_round_trip(tmp_path, suffix):
    gains = Gains.random(3)
    path = gains.save(tmp_path / f"g{suffix}")
    assert Gains.load(path) == gains


def test_default_and_random_are_inside_the_box():
    for gains in (Gains.default(), Gains.centre(), *(Gains.random(s) for s in range(20))):
        v = gains.to_vector()
        assert np.all(v >= LOWER_BOUNDS) and np.all(v <= UPPER_BOUNDS)
    assert Gains.random(1) != Gains.random(2)
    assert Gains.random(1) == Gains.random(1)


def test_wrong_length_is_refused():
    with pytest.raises(InvalidGainsError, match="14 entries"):
        Gains.from_vector(np.ones(13))


def test_nan_is_refused_with_the_gain_name():
    v = Gains.default().to_vector()
    v[8] = math.nan
    with pytest.raises(InvalidGainsError, match="'k_com'"):
        Gains.from_vector(v)


def test_out_of_bounds_names_the_gain_and_its_bounds():
    v = Gains.default().to_vector()
    v[7] = 1.5
    with pytest.raises(InvalidGainsError) as info:
        Gains.from_vector(v)
    assert str(info.value) == "gain 'k_zmp' = 1.5 is out of its bounds [0.5, 1]"


def test_bad_files(tmp_path):
    with pytest.raises(InvalidGainsError, match="cannot read"):
        Gains.load(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InvalidGainsError, match="not valid"):
        Gains.load(bad)
    unknown = tmp_path / "unknown.json"
    data = Gains.default().to_dict() | {"k_magic": 1.0}
    unknown.write_text(json.dumps(data))
    with pytest.raises(InvalidGainsError, match="unknown gain name"):
        Gains.load(unknown)
