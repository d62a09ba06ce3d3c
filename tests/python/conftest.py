"""Settings every test module shares."""

import os

# pytest-xdist runs one worker per core, and PyTorch's thread pool in each (a thread per core,
# spinning between operations) oversubscribes them: beside the Ray sweep's trials the training
# tests ran 10x slower than alone. One PyTorch thread per worker; subprocesses and Ray trials
# inherit it.
os.environ.setdefault("OMP_NUM_THREADS", "1")
