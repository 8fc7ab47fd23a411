"""The symbolic points of a transcribed motion, on which custom terms and the keep-out are written.

:class:`CollocationPoint` is one point of the motion (its cycle, interval, node and time, and
the base curve and fiber states there, in SX). :class:`PathPoints`, a base of
:class:`~snakeplan.ocp.transcription.Transcription`, gives every point of every interval
(:attr:`PathPoints.points`, built on first use: most NLPs never need them) and the fiber
state at the end of each cycle (:meth:`PathPoints.state_at_cycle_end`), from the
transcription's variables, its interval outputs and its base curve.
"""

from __future__ import annotations

from typing import NamedTuple

import casadi as ca


class CollocationPoint(NamedTuple):
    """One point of the transcribed motion, symbolic (SX).

    ``cycle``, ``interval`` and ``j`` place it (tau_j of the interval; j = 0 is the interval's
    start); ``t`` is its time (s), ``r``, ``rdot``, ``rddot`` (m,) the base curve there (rad,
    rad/s, rad/s^2) and ``z`` the fiber states with the phases (nz + nq,).

    Attributes
    ----------
    cycle : int
        The cycle c, 0-based.
    interval : int
        The interval k of the cycle, 0-based.
    j : int
        The node tau_j of the interval; j = 0 is the interval's start.
    t : float
        Its time (s), from the start of the motion.
    r : (m, 1) casadi.SX
        The base configuration there (rad).
    rdot : (m, 1) casadi.SX
        The base rates (rad/s).
    rddot : (m, 1) casadi.SX
        The base accelerations (rad/s^2).
    z : (nz + nq, 1) casadi.SX
        The fiber states with the phases, in the order of ``state_names``.
    """

    cycle: int
    interval: int
    j: int
    t: ca.SX
    r: ca.SX
    rdot: ca.SX
    rddot: ca.SX
    z: ca.SX

    @property
    def signals(self) -> tuple:
        """``(t, r, rdot, rddot, z)``, the arguments of :meth:`Transcription.signals`.

        In the order that method takes them: ``tr.signals(*pt.signals)``.

        Returns
        -------
        tuple
            The point's time (float, s), base curve and fiber states (casadi.SX).
        """
        return self.t, self.r, self.rdot, self.rddot, self.z


class PathPoints:
    """The symbolic points of a transcription's motion (a base of it).

    A base class of :class:`~snakeplan.ocp.transcription.Transcription`, with no constructor
    of its own: its members read the transcription's fiber variables ``Z``, the records of
    its intervals that the collocation leaves (their outputs and the phases at their start),
    ``_aux_part`` and the base curve ``base``.
    """

    @property
    def points(self) -> list[CollocationPoint]:
        """Every point of every interval, symbolic.

        For custom constraints and costs and the planner's keep-out, built on first use (most
        NLPs never need them).

        Returns
        -------
        list of CollocationPoint
            C N (d + 1) points, cycle by cycle, interval by interval, node by node.
        """
        if not hasattr(self, "_points_list"):
            out = []
            d, h, N = self.d, self.h, self.N
            for c, k, a, Q in self._records:
                rel = ca.reshape(self._aux_part(a, "rel"), self.nq, d + 1)
                Zk = self.Z[c][k]
                t0 = (c * N + k) * h
                for j in range(d + 1):
                    r, rd, rdd = self.base(k, self.tau[j] * h)
                    out.append(CollocationPoint(c, k, j, t0 + self.tau[j] * h, r, rd, rdd,
                                                ca.vertcat(Zk[:, j], Q + rel[:, j])))
            self._points_list = out
        return self._points_list

    def state_at_cycle_end(self, c):
        """Return the symbolic fiber state (core states and phases) at the end of cycle c.

        The core states are the variables continuity ties to the cycle's end (the next cycle's
        first node, or ``Zend`` after the last cycle); the phases are accumulated over the
        intervals up to there.

        Parameters
        ----------
        c : int
            The cycle, 0-based.

        Returns
        -------
        (nz + nq, 1) casadi.SX
            The core states, then the phases, in the order of ``state_names``.
        """
        return self._cycle_ends[c]
