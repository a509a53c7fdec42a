"""Clarabel backend (direct API): the power limit is a second-order cone, taken exactly.

min 0.5 v'Hv + f'v s.t. v <= hi, -v <= -lo, ||diag(sqrt c~) v|| <= sqrt(P~).
Set up once; q and b are updated per solve (data updates keep the factorisation pattern).
Tolerances: tol_gap_abs = tol_gap_rel = tol_feas = 1e-10.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from radopt.allocation.base import Allocator
from radopt.status import status_from_clarabel, worst

TOL = 1e-10


class ClarabelAllocator(Allocator):
    """Exact WLS allocator on Clarabel (interior point, conic power constraint)."""

    name = "clarabel"
    scale_small = True  # absolute tolerances: see radopt.allocation.base.SMALL_TARGET

    def _setup(self) -> None:
        import clarabel

        self._cl = clarabel
        sp = self.sp
        m = sp.m
        self.P = sps.triu(sps.csc_matrix(sp.hessian(0.0)), format="csc")
        rows = [sps.eye(m), -sps.eye(m)]
        cones = [clarabel.NonnegativeConeT(2 * m)]
        self.has_soc = bool(np.isfinite(sp.power_budget))
        if self.has_soc:
            rows += [sps.csc_matrix((1, m)), -sps.diags(np.sqrt(sp.c))]
            cones.append(clarabel.SecondOrderConeT(m + 1))
        self.Acon = sps.vstack(rows, format="csc")
        self.cones = cones
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = TOL
        st.presolve_enable = False  # keep the data layout fixed for updates
        self.settings = st
        self.solver = None

    def _b(self, lo, hi):
        parts = [hi, -lo]
        if self.has_soc:
            parts += [[np.sqrt(self.sp.power_budget)], np.zeros(self.sp.m)]
        return np.concatenate(parts)

    def _solve_scaled(self, b, lo, hi):
        q = self.sp.linear(b)
        bb = self._b(lo, hi)
        warm = self.solver is not None
        if warm:
            self.solver.update(q=q, b=bb)
        else:
            self.solver = self._cl.DefaultSolver(
                self.P, q, self.Acon, bb, self.cones, self.settings
            )
        sol = self.solver.solve()
        status = status_from_clarabel(sol.status)
        if warm and not status.usable:
            # An updated solver can fail where a fresh one succeeds: solve again from scratch.
            # Not for "AlmostSolved" (inaccurate, usable): on 1000 random torques with the power
            # limit 13 % of updated solves ended so, their answers as close to the optimum as
            # a fresh solver's (objective within 6e-10 relative either way), and a fresh solve
            # turned only 40 % of them into "Solved" at the cost of a new solver each time.
            self.solver = self._cl.DefaultSolver(
                self.P, q, self.Acon, bb, self.cones, self.settings
            )
            cold = self.solver.solve()
            cold_status = status_from_clarabel(cold.status)
            if cold_status is not status and worst(cold_status, status) is status:  # better
                sol, status = cold, cold_status
        self._note(status, str(sol.status))
        if not status.usable:
            return np.clip(np.zeros(self.sp.m), lo, hi), status, int(sol.iterations)
        return np.clip(np.asarray(sol.x), lo, hi), status, int(sol.iterations)
