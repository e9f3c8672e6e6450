"""A user-defined policy for the study tests: any object with SB3's predict()."""

import numpy as np


class ConstantPolicy:
    """Always the middle of the range (action 0)."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation)
        return np.zeros((len(obs), 1), dtype=np.float32), state


class DiesOutsideTheDriver:
    """Kills its own process (SIGKILL) when it runs anywhere but the test process, whose pid is
    in ``LC_TEST_DRIVER_PID``: a worker that dies mid-shard."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        import os
        import signal

        if str(os.getpid()) != os.environ.get("LC_TEST_DRIVER_PID", str(os.getpid())):
            os.kill(os.getpid(), signal.SIGKILL)
        obs = np.asarray(observation)
        return np.zeros((len(obs), 1), dtype=np.float32), state


class NaNOnWideRanges:
    """Returns NaN for a scenario whose feasible range is wider than 60 m: a policy bug."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float64)
        a = np.where(obs[:, 2] - obs[:, 1] > 60.0, np.nan, 0.0)
        return a.reshape(-1, 1).astype(np.float32), state
