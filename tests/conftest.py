import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def paper():
    from hdfrms_mj.params import load_preset

    return load_preset("paper")
