"""Settings every test module shares."""

import os

# pytest-xdist runs one worker per core, and PyTorch's thread pool in each (a thread per core,
# spinning between operations) oversubscribes them: beside the Ray sweep's trials the training
# tests ran 10x slower than alone. One PyTorch thread per worker; subprocesses and Ray trials
# inherit it.
os.environ.setdefault("OMP_NUM_THREADS", "1")


def pytest_collection_modifyitems(items):
    """The longest tests first, so that the workers finish together instead of one waiting on
    a Ray sweep at the end: the grouped ones (the Ray sweeps, which one worker runs one after
    the other), then the other trainings, then the rest, each in collection order."""

    def rank(item) -> int:
        return 0 if item.get_closest_marker("xdist_group") else 1 if item.get_closest_marker("slow") else 2

    items.sort(key=rank)
