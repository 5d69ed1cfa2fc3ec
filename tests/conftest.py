import os

import pytest
import torch

# headless rendering for every test; must be set before mujoco is first imported
os.environ.setdefault("MUJOCO_GL", "egl")
# Ray on the loopback interface only (a local instance and ray.cluster_utils.Cluster bind
# 127.0.0.1); ray reads it when it is first imported
os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Small linear algebra runs about 100x faster on one thread on a busy 2-core machine."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
