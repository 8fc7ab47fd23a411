"""A transcription's decision vectors in numbers: from a gait, and read back into named arrays.

:class:`Iterates`, a base of :class:`~snakeplan.ocp.transcription.Transcription`, builds a
decision vector from a gait (:meth:`Iterates.guess_from_gait`: :mod:`snakeplan.ocp.guesses`
on the transcription) and reads one back: the knots and the fiber states with the phases at
every point (:meth:`Iterates.unpack`), the phases I_GEO, I_DYN alone (:meth:`Iterates.phases`,
the interval function evaluated on all intervals at once), and the times of the knots and of
the points (:attr:`Iterates.knot_times`, :meth:`Iterates.point_times`). Numbers only (numpy),
for the guesses, a solve's :class:`~snakeplan.solution.Solution` and the reports.
"""

from __future__ import annotations

import numpy as np

from .guesses import guess_from_gait


class Iterates:
    """The numeric decision vectors of a transcription, built and read back (a base of it).

    A base class of :class:`~snakeplan.ocp.transcription.Transcription`, with no constructor
    of its own: its methods read the transcription's sizes (``N``, ``C``, ``d``, ``nz``,
    ``nq``, ``m``), its nodes ``tau`` and step ``h``, and its interval function with the
    positions of each interval's inputs in the decision vector (``interval``,
    ``aux_index``, ``aux_slices``).
    """

    # -- numeric helpers ------------------------------------------------------------------
    @property
    def knot_times(self) -> np.ndarray:
        """Times of the knots of one cycle, t_k = k h, k = 0..N-1.

        Every cycle has the same knots: the base curve is periodic.

        Returns
        -------
        (N,) ndarray
            The knot times (s).
        """
        return np.arange(self.N) * self.h

    def point_times(self) -> np.ndarray:
        """Return the times of every (cycle, interval, tau_j) point.

        t = (c N + k + tau_j) h for cycle c, interval k and node j: the times of the fiber
        states ``unpack(x)["z"]``.

        Returns
        -------
        (C, N, d + 1) ndarray
            The times (s) from the start of the motion.
        """
        c = np.arange(self.C)[:, None, None]
        k = np.arange(self.N)[None, :, None]
        return (c * self.N + k + self.tau[None, None, :]) * self.h

    def guess_from_gait(self, gait, problem=None) -> np.ndarray:
        """Build a decision vector from a gait.

        :func:`snakeplan.ocp.guesses.guess_from_gait` on this transcription.

        Parameters
        ----------
        gait : Gait
            The base curve; its period is scaled to T.
        problem : Problem, optional
            The problem whose rho0 starts the fiber states (default: the one it was built for).

        Returns
        -------
        (n_x,) ndarray
            The decision vector.
        """
        return guess_from_gait(self, gait, problem)

    def unpack(self, x) -> dict:
        """Return named arrays from a decision vector.

        The decision vector's layout read back (knot by knot r_k, rdot_k and each cycle's core
        states; then the end state), with the phases from :meth:`phases`.

        Parameters
        ----------
        x : (n_x,) array_like
            A decision vector of this transcription.

        Returns
        -------
        dict
            ``r`` and ``rdot`` (N, m) ndarray, the knot values (rad) and rates (rad/s); ``z``
            (C, N, d + 1, nz + nq) ndarray, the fiber states with the phases at every point,
            in the order of ``state_names``; ``z_end`` (nz + nq,) ndarray, the same at the end
            of the motion.
        """
        x = np.asarray(x, dtype=float).ravel()
        N, C, d, nz, m = self.N, self.C, self.d, self.nz, self.m
        R = np.zeros((N, m))
        V = np.zeros((N, m))
        Z = np.zeros((C, N, d + 1, nz))
        pos = 0
        for k in range(N):
            R[k] = x[pos:pos + m]
            V[k] = x[pos + m:pos + 2 * m]
            pos += 2 * m
            for c in range(C):
                Z[c, k] = x[pos:pos + nz * (d + 1)].reshape(d + 1, nz)
                pos += nz * (d + 1)
        Zend = x[pos:pos + nz]
        P = self.phases(x)  # (nq, C N (d+1) + 1)
        phases = P[:, :-1].T.reshape(C, N, d + 1, self.nq)
        full = np.concatenate([Z, phases], axis=3)
        return {"r": R, "rdot": V, "z": full, "z_end": np.concatenate([Zend, P[:, -1]])}

    def phases(self, x) -> np.ndarray:
        """Return the phases I_GEO, I_DYN at every path point and at the end of the motion.

        From a decision vector: each interval's phases relative to its start (from the
        interval function, evaluated for all intervals at once) plus the sum of the
        increments of the intervals before it.

        Parameters
        ----------
        x : (n_x,) array_like
            A decision vector of this transcription.

        Returns
        -------
        (nq, C N (d + 1) + 1) ndarray
            Rows I_geo1..3 (then I_dyn1..3 unless purely kinematic), each triple (m, m, rad);
            columns the points interval by interval, node by node, then the end of the motion.
        """
        if not hasattr(self, "_interval_map"):
            self._interval_map = self.interval.map(len(self.aux_index))
        x = np.asarray(x, dtype=float).ravel()
        idx = np.asarray(self.aux_index)  # (C N, len(w))
        A = np.array(self._interval_map(x[idx].T).full())  # (len(a), C N)
        sl, nq, d = self.aux_slices, self.nq, self.d
        dQ = A[int(sl[2]):int(sl[3])]  # (nq, C N)
        rel = A[int(sl[3]):int(sl[4])].reshape(d + 1, nq, -1)  # column-major (nq, d + 1) per interval
        start = np.cumsum(dQ, axis=1) - dQ  # phases at each interval's start
        pts = start[None, :, :] + rel  # (d + 1, nq, C N)
        cols = pts.transpose(1, 2, 0).reshape(nq, -1)  # interval by interval, point by point
        return np.hstack([cols, np.sum(dQ, axis=1, keepdims=True)])
