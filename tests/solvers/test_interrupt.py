"""Ctrl-C during an IPOPT solve stops the command, not just one start of a multi-start."""
import os
import signal
import threading

import casadi as ca
import pytest

from synth.synthesis.solvers import ipopt_stats


class _FirstIterate(ca.Callback):
    """An IPOPT iteration callback that sets an event at the first iterate: the solve has started."""

    def __init__(self, nx: int):
        ca.Callback.__init__(self)
        self.nx, self.started = nx, threading.Event()
        self.construct("started", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        return ca.Sparsity.dense(self.nx) if n in ("x", "lam_x") else ca.Sparsity.dense(1 if n == "f" else 0)

    def eval(self, arg):
        self.started.set()
        return [0]


def test_ctrl_c_inside_ipopt_raises_keyboard_interrupt():
    """SIGINT from another thread once IPOPT has iterated, into a solve that cannot finish on its own."""
    x = ca.MX.sym("x", 50)
    cb = _FirstIterate(50)
    sender = threading.Thread(target=lambda: cb.started.wait(60) and os.kill(os.getpid(), signal.SIGINT))
    # never converges (tol 1e-300, a million iterations): only the interrupt can end it
    s = ca.nlpsol("s", "ipopt", {"x": x, "f": ca.sumsqr(ca.sin(x) * ca.cos(ca.cumsum(x)))},
                  {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-300,
                   "ipopt.max_iter": 1_000_000, "iteration_callback": cb})
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    sender.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            s(x0=1)
            ipopt_stats(s)
    finally:
        sender.join()
        signal.signal(signal.SIGINT, previous)
    assert cb.started.is_set()
