"""Entry point of an automaton worker process: ``python -m cavis.automaton._worker FD``.

Started by :mod:`cavis.automaton.team`, never imported by it. ``FD`` is the
worker's end of a socket to the parent. Messages (tuples, answered with None
or an error text; ``detach`` and ``seed`` get no answer of their own):

- ``("attach", key, total, shape, t_ext, periodic, block_words)``, followed
  on the socket by the shared memory's file descriptor: map the planes of an
  automaton and keep a kernel for them;
- ``("step", key, src, oldest, general, seeded, z0, z1)``: one step of z range
  ``z0:z1``;
  with ``seeded``, a ``("seed", key, items, places)`` message follows: the
  ``(start, stop)`` places of this range's sorted positions in the shared
  positions map, whose bits are set after the rules (``items`` not None: a
  new map of that many items, whose file descriptor follows);
- ``("detach", key)``: forget the automaton.

The process exits when the parent closes the socket (or dies); it ignores
SIGINT, which a Ctrl-C sends to the parent's whole process group.
"""

from __future__ import annotations

import errno
import os
import signal
import socket
import sys
from multiprocessing.connection import Connection

import numpy as np

from cavis.automaton.rules import StepKernel
from cavis.automaton.seeding import SeedTarget
from cavis.automaton.team import map_fd, wait_readable


def _receive_fd(sock):
    """The file descriptor sent after the last message."""
    _, fds, _, _ = socket.recv_fds(sock, 1, 1)
    if not fds:
        raise EOFError("no file descriptor")
    return fds[0]


def _map_received(sock, shape, dtype=np.uint64):
    """Map the file descriptor sent after the last message (read first, whatever happens next)."""
    fd = _receive_fd(sock)
    try:
        return map_fd(fd, shape, dtype)
    finally:
        os.close(fd)


def serve(conn, sock):
    """Answer the parent's messages until it closes the socket."""
    attached = {}
    while True:
        wait_readable(conn)
        try:
            message = conn.recv()
            op, key = message[0], message[1]
            if op == "detach":
                attached.pop(key, None)
                continue
            if op == "seed":  # the positions of a step that failed before it read them
                if message[2] is not None:
                    os.close(_receive_fd(sock))  # and the descriptor that came with them
                continue
            answer = _handle(op, key, message[2:], attached, conn, sock)
        except (EOFError, OSError) as exc:
            if isinstance(exc, EOFError) or exc.errno in (errno.EPIPE, errno.ECONNRESET, errno.EBADF):
                return  # the parent closed the socket or died
            answer = f"{type(exc).__name__}: {exc}"
        try:
            conn.send(answer)
        except OSError:
            return  # the parent is gone


def _handle(op, key, args, attached, conn, sock):
    """Carry out an "attach" or a "step"; return None or the error text for the parent.

    A function of its own, so that its arrays are released when it returns
    (a detached automaton's memory must not stay mapped here).
    """
    try:
        if op == "attach":
            total, shape, t_ext, periodic, block_words = args
            planes = _map_received(sock, total)
            kernel = StepKernel(shape, t_ext, periodic, block_words=block_words)
            n = kernel.nplanes
            # fixed views (the kernel knows its compiled runs by the arrays' identity)
            views = [planes[:n], planes[n : 2 * n], *planes[2 * n :]]
            attached[key] = [kernel, SeedTarget(shape, t_ext), views, None]
        elif op == "step":
            src, oldest, general, seeded, z0, z1 = args
            kernel, target, views, positions = attached[key]
            nxt = views[1 - src]
            kernel.run(views[src], nxt, None if oldest is None else views[2 + oldest], z0, z1, general=general)
            if seeded:
                wait_readable(conn)
                seed = conn.recv()  # EOFError: the parent is gone
                if seed[0] != "seed" or seed[1] != key:
                    sys.exit(f"cavis automaton worker: expected the positions of step {key}, got {seed[0]!r}")
                _, _, items, places = seed
                if items is not None:
                    positions = attached[key][3] = _map_received(sock, (items,), np.int64)
                flat = nxt.reshape(-1)
                for a, b in places:
                    target.apply(flat, positions[a:b])
        else:
            raise ValueError(f"unknown message {op!r}")
        return None
    except (EOFError, OSError):
        raise
    except Exception as exc:  # reported to the parent, which raises it
        return f"{type(exc).__name__}: {exc}"


if __name__ == "__main__":
    # Ctrl-C reaches the whole process group: the parent handles it, and the
    # worker ends when the parent closes the socket
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    fd = int(sys.argv[1])
    serve(Connection(os.dup(fd)), socket.socket(fileno=fd))
