"""ilcframe.tendon.results.paper_claims on synthetic per-trial metrics: each claim's ``holds`` is its number against
its threshold (the best of the other controllers), so a claim that is false is reported as not holding.

Reference values: the synthetic tables themselves (variances, mean |DIP error|, RMS and settling times chosen so
that each claim holds, then so that it does not, and ties); comparisons are exact (no arithmetic but sums)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from ilcframe.tendon.results import paper_claims, results_table

CLAIMS = (
    "FBSDE has the lowest terminal variance",
    "iLQG is worst on the DIP joint",
    "MPPI converges fastest",
    "MPPI converges fastest (lowest RMS distance to the target)",
)


def metrics(errors: list[tuple[float, float, float]], rms: float) -> pd.DataFrame:
    """A per-trial metrics table (the columns ``terminal_summary`` reads) with the given terminal errors (rad)."""
    e = np.asarray(errors, float)
    return pd.DataFrame({
        "status": "ok",
        "terminal_error_mcp_rad": e[:, 0],
        "terminal_error_pip_rad": e[:, 1],
        "terminal_error_dip_rad": e[:, 2],
        "terminal_error_rad": np.linalg.norm(e, axis=1),
        "rms_joint_error_rad": rms,
        "control_effort": 1.0,
    })


# spread (variance), |DIP| and RMS per controller: the paper's claims all hold here
SPREAD = {"ilqg": 0.02, "mppi": 0.03, "fbsde": 0.01}
DIP = {"ilqg": 0.05, "mppi": 0.03, "fbsde": 0.01}
RMS = {"ilqg": 0.30, "mppi": 0.20, "fbsde": 0.40}
SETTLING = {"ilqg": 0.26, "mppi": 0.16, "fbsde": 0.30}


def claims(spread=SPREAD, dip=DIP, rms=RMS, settling=SETTLING) -> pd.DataFrame:
    groups = {n: metrics([(s, s, dip[n] + s), (-s, -s, dip[n] - s)], rms[n]) for n, s in spread.items()}
    return paper_claims(results_table(groups), settling).set_index("claim")


def expected_numbers(spread, dip, rms, settling) -> dict[str, dict[str, float]]:
    """Each claim's numbers as the synthetic tables give them (variance: 3 joints x 2 s^2, ddof = 1)."""
    return {
        CLAIMS[0]: {n: 3 * 2 * s**2 for n, s in spread.items()},
        CLAIMS[1]: dict(dip),
        CLAIMS[2]: dict(settling),
        CLAIMS[3]: dict(rms),
    }


def check_rows(table: pd.DataFrame, spread=SPREAD, dip=DIP, rms=RMS, settling=SETTLING) -> None:
    """Every row's value and threshold are the claim's numbers, and ``holds`` is their strict comparison."""
    numbers = expected_numbers(spread, dip, rms, settling)
    assert list(table.index) == list(CLAIMS)
    for claim, row in table.iterrows():
        own = numbers[claim][row["subject"]]
        others = [v for n, v in numbers[claim].items() if n != row["subject"]]
        threshold = min(others) if row["relation"] == "<" else max(others)
        assert row["value"] == pytest.approx(own, rel=1e-12), claim
        assert row["threshold"] == pytest.approx(threshold, rel=1e-12), claim
        truth = own < threshold if row["relation"] == "<" else own > threshold
        assert isinstance(row["holds"], (bool, np.bool_)) and bool(row["holds"]) == truth, claim


def test_every_claim_holds_when_its_numbers_say_so() -> None:
    table = claims()
    check_rows(table)
    assert table["holds"].all()
    assert table.loc[CLAIMS[1], ["subject", "relation"]].tolist() == ["ilqg", ">"]


def test_every_claim_is_reported_as_not_holding_when_its_numbers_say_so() -> None:
    spread = {"ilqg": 0.005, "mppi": 0.03, "fbsde": 0.01}  # iLQG has the lowest variance (as measured, 128 taps)
    dip = {"ilqg": 0.008, "mppi": 0.040, "fbsde": 0.014}  # MPPI is worst on the DIP (as measured)
    rms = {"ilqg": 0.243, "mppi": 0.320, "fbsde": 0.428}  # iLQG's RMS is lowest (as measured)
    settling = {"ilqg": 0.10, "mppi": 0.16, "fbsde": 0.30}  # iLQG settles first
    table = claims(spread, dip, rms, settling)
    check_rows(table, spread, dip, rms, settling)
    assert not table["holds"].any(), table[["holds", "value", "threshold"]]


def test_a_tie_or_a_nan_does_not_hold() -> None:
    tie = {"ilqg": 0.30, "mppi": 0.20, "fbsde": 0.20}  # MPPI only as good as FBSDE: not the fastest
    settling = {"ilqg": 0.26, "mppi": math.inf, "fbsde": math.inf}  # neither ever settles
    table = claims(rms=tie, settling=settling)
    assert not table.loc[CLAIMS[3], "holds"] and not table.loc[CLAIMS[2], "holds"]
    nan = claims(rms={"ilqg": 0.30, "mppi": float("nan"), "fbsde": 0.40})
    assert not nan.loc[CLAIMS[3], "holds"]


def test_claims_need_all_three_controllers() -> None:
    groups = {n: metrics([(s, s, s), (-s, -s, -s)], RMS[n]) for n, s in SPREAD.items() if n != "fbsde"}
    assert paper_claims(results_table(groups), SETTLING).empty
    no_settling = claims(settling={"ilqg": 0.2, "mppi": 0.1})  # one controller's settling time missing
    assert CLAIMS[2] not in no_settling.index and len(no_settling) == 3
