"""The ``campaign`` config section: how many trials, the seed, and the stop rules.

Keys (all validated; a bad one raises ConfigError naming ``campaign.<key>``):

- ``n_trials``          trials to run (>= 1). May be raised on resume.
- ``seed``              the campaign seed; trial k draws from ``SeedSequence(seed, spawn_key=(k,))``.
- ``tol``               stop early once the primary metric is <= tol (same unit as the metric); null = never.
- ``divergence_factor`` the run diverges when the primary metric exceeds this factor times trial 1's (or is NaN/inf).
- ``fault_policy``      what a failed trial (object dropped, ...) does: ``continue`` from the last good memory,
                        or ``stop`` the campaign.
- ``progress``          show a progress bar on stderr.
- ``live``              stream the running campaign to Foxglove over WebSocket (``ilcframe.live``) on
                        ``live_port`` (0: a free port), every ``live_decimation``-th sample.
- ``strict_code``       on resume, refuse to continue under other code than the run was made with (another
                        ilcframe version or source digest, recorded in run.json); false: warn, naming what differs.
"""

from __future__ import annotations

from dataclasses import dataclass

from ilcframe.config.sections import check

FAULT_POLICIES = ("continue", "stop")


@dataclass(frozen=True)
class CampaignConfig:
    n_trials: int = 12
    seed: int = 0
    tol: float | None = None
    divergence_factor: float = 10.0
    fault_policy: str = "continue"
    progress: bool = True
    live: bool = False
    live_port: int = 8765
    live_decimation: int = 5
    strict_code: bool = False

    def __post_init__(self) -> None:
        for name in ("n_trials", "seed"):
            value = getattr(self, name)
            check(isinstance(value, int) and not isinstance(value, bool), name, f"must be an integer, got {value!r}")
        check(self.n_trials >= 1, "n_trials", f"must be a positive integer, got {self.n_trials}", ">= 1")
        check(self.seed >= 0, "seed", f"must be a non-negative integer, got {self.seed}", ">= 0")
        check(self.tol is None or self.tol >= 0, "tol", f"must be >= 0 or null, got {self.tol}")
        check(
            self.divergence_factor > 1,
            "divergence_factor",
            f"must be > 1 (a multiple of trial 1's error), got {self.divergence_factor}",
        )
        check(0 <= self.live_port <= 65535, "live_port", f"must be a TCP port, got {self.live_port}", "0..65535")
        check(self.live_decimation >= 1, "live_decimation", f"must be >= 1, got {self.live_decimation}")
        check(
            self.fault_policy in FAULT_POLICIES,
            "fault_policy",
            f"unknown policy {self.fault_policy!r}",
            ", ".join(FAULT_POLICIES),
        )


#: keys that may change on resume without making the stored memory meaningless
RESUMABLE_KEYS = ("campaign.n_trials", "campaign.tol", "campaign.divergence_factor", "campaign.progress",
                  "campaign.fault_policy", "campaign.strict_code", "campaign.live", "campaign.live_port",
                  "campaign.live_decimation",
                  # where the plant runs, not what it is: a run may resume against a rig back on another port
                  "plant.remote", "plant.retries", "plant.timeout_s", "plant.token")
