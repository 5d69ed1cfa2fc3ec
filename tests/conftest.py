import os

import pytest
import torch

# headless rendering for every test; must be set before mujoco is first imported
os.environ.setdefault("MUJOCO_GL", "egl")
# a local Ray instance (or cluster) binds the loopback interface only; read when ray is imported
os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Small linear algebra runs about 100x faster on one thread on a busy 2-core machine."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
