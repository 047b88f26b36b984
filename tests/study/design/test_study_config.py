"""The plain study's configuration (omniq.study.design.study.StudyConfig)."""

from __future__ import annotations

import pytest

from omniq.study.design.study import StudyConfig


@pytest.mark.parametrize("field, value", [("seeds", 0), ("workers", 0), ("grid_seeds", -1), ("seeds", 2.5)])
def test_study_config_refuses_bad_counts(field, value) -> None:
    from omniq.errors import ConfigError

    with pytest.raises(ConfigError, match=field):
        StudyConfig(**{field: value})
