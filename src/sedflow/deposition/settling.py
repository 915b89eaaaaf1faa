"""Public entry to the settling kernel of stage 1, for code that follows single test grains
through a bed (:mod:`sedflow.grains.tortuosity`) rather than depositing them.

``settle_grain`` drops one sphere and follows it (fall, slide on one grain, roll in the groove
of two) to rest or to a status; ``work_buffers`` allocates the scratch arrays it needs; the
status codes and limits are those of the kernel. Arrays and scalars in and out, no I/O.
"""

from ._settle import (
    CYCLING,
    FLOOR,
    MAX_EVENTS,
    N_COUNTERS,
    OVERFLOW,
    SETTLED,
    settle_grain,
    work_buffers,
)

__all__ = ["CYCLING", "FLOOR", "MAX_EVENTS", "N_COUNTERS", "OVERFLOW", "SETTLED",
           "settle_grain", "work_buffers"]
