"""Parameter groups reject bad values with an error naming the field."""

import math

import pytest

from glovebox_env import (
    ConfigurationError,
    FeedbackGains,
    HandParams,
    IndexingMode,
    MasterParams,
    SlaveControllerParams,
)


@pytest.mark.parametrize(
    ("factory", "kwargs", "message"),
    [
        (MasterParams, {"peak_force_n": -1.0}, r"MasterParams.peak_force_n must be positive"),
        (MasterParams, {"motion_scale": math.nan}, r"MasterParams.motion_scale must be positive"),
        (MasterParams, {"force_scale": -0.1}, r"MasterParams.force_scale must be >= 0"),
        (MasterParams, {"command_delay_s": math.inf}, r"MasterParams.command_delay_s must be >= 0"),
        (MasterParams, {"continuous_force_n": 50.0}, r"continuous_force_n exceeds peak_force_n"),
        (MasterParams, {"indexing_mode": "all"}, r"must be an IndexingMode"),
        (HandParams, {"stiffness_n_per_m": 0.0}, r"HandParams.stiffness_n_per_m must be positive"),
        (FeedbackGains, {"tracking_deadband_m": -0.01}, r"FeedbackGains.tracking_deadband_m must be >= 0"),
        (SlaveControllerParams, {"max_linear_speed_m_s": 0.0}, r"SlaveControllerParams.max_linear_speed_m_s"),
    ],
)
def test_bad_parameters_name_the_field(factory, kwargs, message):
    with pytest.raises(ConfigurationError, match=message):
        factory(**kwargs)


def test_defaults_are_valid_and_frozen():
    params = MasterParams()
    assert params.indexing_mode is IndexingMode.ALL and params.command_delay_s == 0.0
    with pytest.raises(AttributeError):
        params.force_scale = 1.0  # type: ignore[misc]
