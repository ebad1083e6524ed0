"""IPOPT's options for every NLP method (optimize, free_control, pc, pc-optimal): one place.

Quiet unless ASCENT_IPOPT_PRINT sets IPOPT's print level (0-12), CasADi's "NaN detected"
evaluation warnings included (a trial step outside the model's domain, which IPOPT's line
search backs off from; the return status tells a real failure); tolerance TOLERANCE on the
scaled NLP error; the caller gives the iteration limit, the constraint-violation tolerance
(in its constraints' scaled units) and any `acceptable_*` options (IPOPT's second, looser
stopping test) by their IPOPT names.
"""

import os
from typing import Any

PRINT_ENV = "ASCENT_IPOPT_PRINT"
TOLERANCE = 1e-8


def ipopt_options(max_iter: int, constr_viol_tol: float, **acceptable: float) -> dict[str, Any]:
    """CasADi nlpsol options for IPOPT: max_iter iterations, constraints met to
    constr_viol_tol; acceptable: e.g. acceptable_tol=1e-3 -> "ipopt.acceptable_tol"."""
    return {
        "ipopt.print_level": int(os.environ.get(PRINT_ENV, "0")),
        "ipopt.sb": "yes",
        "print_time": False,
        "show_eval_warnings": os.environ.get(PRINT_ENV, "0") != "0",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": TOLERANCE,
        "ipopt.constr_viol_tol": constr_viol_tol,
    } | {f"ipopt.{name}": value for name, value in acceptable.items()}
