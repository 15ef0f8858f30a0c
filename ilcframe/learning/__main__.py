"""``python -m ilcframe.learning COMMAND``: tools for an experiment's learning law.

    python -m ilcframe.learning check experiment=finger [overrides...] [--json] [--out FIG.png] [--no-lifted]

``check`` (:mod:`ilcframe.learning.check`, printed and drawn by :mod:`ilcframe.learning.check_cli`): the
convergence and robustness check of the experiment's learner on its declared plant model G, for a learner whose
update is linear, u_{k+1} = Q u_k + Q L e_k:

    c(w) = sigma_max( Q(e^jw) (I - L(e^jw) G(e^jw)) ),  margin = 1 - max_w c(w)     (frequency domain)
    M = Q (I - L G) on the lifted trial: rho(M) < 1 converges, ||M||_2 < 1 converges monotonically

and a figure of both. Exit status: 0 checked (whatever the verdict), 2 bad input (unknown experiment, bad
override, a learner that is not linear, an experiment without a lifted plant model). ILCFRAME_DEBUG=1 shows the
traceback of an error.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

CHECK_HELP = ("the convergence and robustness check of an experiment's learner on its plant model: "
              "c(w) = sigma_max(Q (I - L G)) over frequency, the lifted spectral radius and 2-norm, a verdict, "
              "a figure")
CHECK_EPILOG = """\
examples:
  python -m ilcframe.learning check experiment=finger
  python -m ilcframe.learning check experiment=finger learner.name=p_type learner.kLP=0.5 --json
  python -m ilcframe.learning check experiment=finger task.hold_after=8 --no-lifted

exit status: 0 checked (whatever the verdict), 2 bad input (unknown experiment, bad override, a learner that
is not linear, an experiment without a lifted plant model)"""


def _parser() -> argparse.ArgumentParser:
    from ilcframe.learning import check_cli

    p = argparse.ArgumentParser(prog="python -m ilcframe.learning", description="Tools for an experiment's "
                                "learning law (ILC).", epilog="Each command has --help.")
    sub = p.add_subparsers(dest="command", title="commands", metavar="COMMAND")
    c = sub.add_parser("check", help=CHECK_HELP, description=CHECK_HELP[0].upper() + CHECK_HELP[1:] + ".",
                       epilog=CHECK_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    check_cli.add_arguments(c)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    from ilcframe.learning import check_cli

    argv = list(sys.argv[1:] if argv is None else argv)
    p = _parser()
    if not argv:
        p.print_help()
        return 0
    args = p.parse_args(argv)
    if args.command == "check":
        return check_cli.report_errors(check_cli.run, args)
    p.print_help()
    return 2


if __name__ == "__main__":
    sys.exit(main())
