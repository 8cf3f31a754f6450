"""The delay buffer: restore at the PPS time, fuse, replay windows and in-window updates."""

import numpy as np

from vehicle_sim.nav.delay import DelayBuffer


class _Counter:
    """A stand-in filter whose state is the list of operations applied."""

    def __init__(self):
        self.ops = ()

    def snapshot(self):
        return self.ops

    def restore(self, snap):
        self.ops = snap


def _stepper(filt):
    """A propagate callback: one "imu<k>" operation per replayed window, then its snapshot."""

    def propagate(slots):
        for slot in slots:
            filt.ops = filt.ops + (f"imu{round(slot.t_s / 0.004)}",)
            slot.snap = filt.snapshot()

    return propagate


def _buffer_with_events(filt, n=10):
    buf = DelayBuffer(8)
    for k in range(n):
        filt.ops = filt.ops + (f"imu{k}",)
        buf.push(k * 0.004, np.zeros(3), np.zeros(3), 0.004, filt.snapshot())
        if k % 3 == 0:
            ev = lambda k=k: setattr(filt, "ops", filt.ops + (f"mag{k}",))  # noqa: E731
            ev()
            buf.attach(ev)
    return buf


def test_delayed_fusion_replays_windows_and_in_window_updates_in_order():
    f = _Counter()
    buf = _buffer_with_events(f)
    live = f.ops
    replayed = buf.fuse_delayed(0.021, f.restore, _stepper(f), lambda: setattr(f, "ops", f.ops + ("gps",)))
    assert replayed == 4  # slots at 24, 28, 32, 36 ms follow the 20 ms one
    gps = f.ops.index("gps")
    assert f.ops[:gps] == live[: live.index("imu5") + 1]
    assert [o for o in f.ops if o != "gps"] == list(live)


def test_fix_older_than_the_buffer_is_not_fused():
    f = _Counter()
    buf = _buffer_with_events(f)
    before = f.ops
    assert buf.fuse_delayed(0.001, f.restore, _stepper(f), lambda: None) == -1
    assert f.ops == before


def test_a_later_older_stamped_fix_replays_the_earlier_one():
    f = _Counter()
    buf = _buffer_with_events(f)
    step = _stepper(f)
    buf.fuse_delayed(0.030, f.restore, step, lambda: setattr(f, "ops", f.ops + ("gps1",)))
    buf.fuse_delayed(0.025, f.restore, step, lambda: setattr(f, "ops", f.ops + ("gps2",)))
    assert f.ops.count("gps1") == 1 and f.ops.count("gps2") == 1
    assert f.ops.index("gps2") < f.ops.index("gps1")


def _merging_stepper(filt):
    """A propagate callback that integrates each pair of windows as one, as the replay merge does."""

    def propagate(slots):
        for k in range(0, len(slots), 2):
            pair = slots[k : k + 2]
            filt.ops = filt.ops + ("+".join(f"imu{round(s.t_s / 0.004)}" for s in pair),)
            for s in pair[:-1]:
                s.snap = None
            pair[-1].snap = filt.snapshot()

    return propagate


def test_a_fix_inside_a_merged_stretch_restores_the_snapshot_before_it():
    f = _Counter()
    buf = _buffer_with_events(f)  # slots 8..36 ms, mag updates at 12, 24, 36 ms
    step = _merging_stepper(f)
    buf.fuse_delayed(0.017, f.restore, step, lambda: setattr(f, "ops", f.ops + ("gps1",)))
    # The 20 ms window was merged with the 24 ms one and lost its snapshot: a fix valid at
    # 21 ms restores the 16 ms one (gps1 included), replays the 20 ms window, then fuses.
    assert buf.fuse_delayed(0.021, f.restore, step, lambda: setattr(f, "ops", f.ops + ("gps2",))) == 5
    gps2 = f.ops.index("gps2")
    assert f.ops[gps2 - 2 : gps2] == ("gps1", "imu5")
    assert f.ops[gps2 + 1 :] == ("imu6", "mag6", "imu7+imu8", "imu9", "mag9")
