"""One evaluation's memo scope: forward kinematics (and what is derived from it) computed once.

A metric sum M + G_joint + G_obst, a guard pass over several checks or a scoring pass asks
the arm's kinematics of the same q tensor several times. Inside a :func:`shared_kinematics`
block, every memo keyed by that tensor (the chain's joint frames, M(q) and its factor, a
collision provider's link poses) is kept, and all are dropped when the outermost block
ends, so in-place changes of q outside the block are always seen.

It lives in ``robot/`` beside the kinematic chain that memoises the most, below every layer
that opens such a block (``metrics``, ``collision``, ``geodesics``, ``evaluation``): each
of them may import it without reaching into the chain's module, and the scope itself knows
nothing of what is memoised (plain Python, no torch).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

_FORGET: list[Callable[[], object]] | None = None  # while a shared_kinematics block is open


@contextmanager
def shared_kinematics() -> Iterator[None]:
    """Within this block, chains reuse joint frames computed for the same q tensor object.

    Used by summed metrics: M(q), joint-limit and collision terms evaluate FK once. The
    memo is dropped on exit, so in-place changes of q outside the block are always seen.
    Nested blocks share the outermost one's memo (an inner block must not drop it). Other
    memos keyed by what the block computes register with :func:`forget_at_block_exit`.
    """
    global _FORGET
    if _FORGET is not None:
        yield
        return
    _FORGET = []
    try:
        yield
    finally:
        forget, _FORGET = _FORGET, None
        for f in forget:
            f()


def in_shared_kinematics() -> bool:
    """Whether a :func:`shared_kinematics` block is open (memos made now are dropped at its end)."""
    return _FORGET is not None


def forget_at_block_exit(forget: Callable[[], object]) -> bool:
    """Inside a :func:`shared_kinematics` block: call ``forget`` when the outermost block
    ends and return True; outside one: False (nothing is registered)."""
    if _FORGET is None:
        return False
    _FORGET.append(forget)
    return True
