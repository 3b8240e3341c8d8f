"""The TDMA radio link between the ground station and the drones.

Time is cut into slots of ``slot_s``. A frame is one beacon slot (the ground station
broadcasts) followed by one slot per drone, so frame ``f`` puts drone ``i``'s slot at
``((N + 1) f + i + 1) * slot_s`` and lasts ``(N + 1) * slot_s``. In drone ``i``'s slot:

1. the ground station sends the command at the head of drone ``i``'s queue, if any (one packet),
   and the latest velocity setpoint streamed to it, if any (:mod:`server.sim.streaming`; it
   rides the same downlink packet and is lost with it);
2. the drone answers with a telemetry packet: its state at the slot and the highest command
   ``seq`` it has received (including one just received in this slot) and completed.

Each packet reaches the other side ``latency_s`` after its slot, unless lost (see
:class:`LossChannel`). The ground station learns that a command arrived only from telemetry,
so a command is resent in the drone's next slot until telemetry acknowledges it; the resend
policy and retry limit live in :mod:`server.sim.commands`. A drone hears the ground station in
the beacon slot and whenever a command reaches it; the engine fails a drone safe when it has
heard nothing for the failsafe timeout.

Cost per physics step: the slots inside a step form at most a few contiguous runs of drone
ids, so telemetry and losses are handled with slices; only commands (sparse) are handled one
by one. A beacon costs O(N) once per frame.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from server.sim.config import LinkConfig
from server.sim.streaming import SetpointStream

#: Per-drone counters the link keeps, beyond ``planner.recording.LINK_STATS``.
TELEMETRY_STATS = ("telemetry_sent", "telemetry_lost")

_EPS_SLOTS = 1e-9  # tolerance when turning a time into a slot index
_EPS_TIME_S = 1e-9  # tolerance when comparing slot times computed in different ways


class LossChannel:
    """Decides which packets are lost; one packet per drone in each call.

    ``bernoulli``: each packet is lost independently with ``loss_prob``.
    ``gilbert_elliott``: each drone's channel is a Markov chain that is good (no loss) or bad
    (every packet lost), stepped once per packet. Leaving the bad state has probability
    ``1 / burst_length_packets`` per packet and entering it ``p_bg * p / (1 - p)``, so bursts
    last ``burst_length_packets`` on average and the long-run loss rate is ``p = loss_prob``.
    (When that entry probability would exceed 1, it is 1 and bursts are longer instead.)
    """

    def __init__(self, config: LinkConfig, n: int, rng: np.random.Generator) -> None:
        self.model = config.loss_model
        self.burst_length_packets = config.burst_length_packets
        self._rng = rng
        self._bad = np.zeros(n, dtype=bool)
        self.set_loss_prob(config.loss_prob)
        if self.model == "gilbert_elliott":
            self._bad[:] = rng.random(n) < self.loss_prob  # start in the stationary mix

    def set_loss_prob(self, loss_prob: float) -> None:
        """Change the loss probability from now on (e.g. to jam the link in an experiment)."""
        if not 0.0 <= loss_prob <= 1.0:
            raise ValueError(f"loss probability must be between 0 and 1, got {loss_prob}")
        self.loss_prob = float(loss_prob)
        p = self.loss_prob
        if p == 0.0:
            self._bad[:] = False  # turning the loss off clears every channel at once
        leave = 1.0 / self.burst_length_packets
        enter = 1.0 if p >= 1.0 else leave * p / (1.0 - p)
        if enter > 1.0:
            enter, leave = 1.0, (1.0 - p) / p
        self._p_enter_bad, self._p_leave_bad = enter, leave

    def lost(self, drones: slice) -> np.ndarray:
        """(k,) bool: which of one packet per drone in ``drones`` are lost."""
        bad = self._bad[drones]
        if self.loss_prob == 0.0:
            return np.zeros(bad.shape[0], dtype=bool)  # a perfect link draws nothing
        u = self._rng.random(bad.shape[0])
        if self.model == "bernoulli":
            return u < self.loss_prob
        bad = np.where(bad, u >= self._p_leave_bad, u < self._p_enter_bad)
        self._bad[drones] = bad
        return bad.copy()


class SlotRun(NamedTuple):
    """Consecutive slots of one frame inside a time window: drones ``first..stop-1``.

    ``beacon_s`` is the time of the frame's beacon slot when it falls in the window.
    ``first_slot_s`` is the time of drone ``first``'s slot.
    """

    frame: int
    first: int
    stop: int
    first_slot_s: float
    beacon_s: float | None


class TdmaSchedule:
    """Slot times of a frame of ``n`` drone slots plus the beacon slot."""

    def __init__(self, n: int, slot_s: float) -> None:
        self.n = n
        self.slot_s = slot_s
        self.slots_per_frame = n + 1

    @property
    def frame_s(self) -> float:
        return self.slots_per_frame * self.slot_s

    def slot_time(self, frame: int, drone: int) -> float:
        """Seconds at which drone ``drone``'s slot of frame ``frame`` begins."""
        return (frame * self.slots_per_frame + drone + 1) * self.slot_s

    def first_slot_at_or_after(self, drone: int, t_s: float) -> float:
        """The earliest slot of ``drone`` that begins at or after ``t_s``."""
        frame = math.ceil((t_s / self.slot_s - drone - 1) / self.slots_per_frame - _EPS_SLOTS)
        return self.slot_time(max(frame, 0), drone)

    def runs(self, t0_s: float, t1_s: float) -> list[SlotRun]:
        """The slots beginning in ``[t0_s, t1_s)``, split into runs within one frame each."""
        slot_s, per_frame = self.slot_s, self.slots_per_frame
        g = math.ceil(t0_s / slot_s - _EPS_SLOTS)
        g_end = math.ceil(t1_s / slot_s - _EPS_SLOTS)
        out = []
        while g < g_end:
            frame, k = divmod(g, per_frame)
            frame_g = frame * per_frame
            stop_g = min(g_end, frame_g + per_frame)
            first = k - 1 if k else 0
            # drone ``first``'s slot time, as slot_time(frame, first) computes it
            out.append(SlotRun(frame, first, stop_g - frame_g - 1, (frame_g + first + 1) * slot_s,
                               None if k else g * slot_s))
            g = stop_g
        return out


#: Columns of a telemetry report (one float64 row per report; seqs are exact below 2**53).
REPORT_COLUMNS = ("x", "y", "z", "vx", "vy", "vz", "state", "battery_pct", "received_seq",
                  "completed_seq", "sampled_s")
_POS, _VEL, _STATE, _BATTERY, _RECEIVED, _COMPLETED, _SAMPLED = (
    slice(0, 3), slice(3, 6), 6, 7, 8, 9, 10)


class TelemetrySource(Protocol):
    """The drones' side: fills report rows for a run of drones."""

    def report(self, drones: slice, out: np.ndarray) -> None:
        """Write columns ``x .. completed_seq`` of :data:`REPORT_COLUMNS` for ``drones``."""


class Station(Protocol):
    """The ground-station side of the link (:class:`server.sim.commands.GroundStation`)."""

    ready: np.ndarray  # (N,) bool: a command is waiting to be (re)sent to that drone
    has_queued: bool  # any drone has a command waiting (else ``ready`` is all False)

    def transmit(self, drone: int, t_s: float) -> CommandPacket | None:
        """The packet to send in ``drone``'s slot at ``t_s``, or None (it gave up)."""

    def heard(self, drones: np.ndarray, t_s: float) -> None:
        """Telemetry from ``drones`` (each once) has just arrived (the board is up to date)."""


@dataclass(slots=True)
class CommandPacket:
    """One transmission of a command; ``payload`` is the ground station's record of it."""

    seq: int
    drone: int
    attempt: int  # 1 for the first try
    payload: object
    arrive_s: float = 0.0
    lost: bool = False


@dataclass(slots=True)
class _TelemetryBatch:
    """Reports of drones ``first .. first + k - 1`` sent in consecutive slots."""

    first: int
    arrive_s: np.ndarray  # (k,)
    ok: np.ndarray | None  # (k,) bool: not lost; None when all arrive
    rows: np.ndarray  # (k, len(REPORT_COLUMNS))
    all_ok: bool  # none lost (the common case: slices instead of masks)
    next_arrival_s: float  # arrive_s[done]
    done: int = 0  # how many of the batch have been handed over


class TelemetryBoard:
    """What the ground station has heard from each drone, and the reports still in the air.

    ``rows`` (N, len(REPORT_COLUMNS)) holds the last report heard from each drone; the
    properties are views into it. Before any report the ground station knows where it placed
    the drones, at t = 0.
    """

    def __init__(self, home: np.ndarray, state: np.ndarray) -> None:
        n = home.shape[0]
        self.rows = np.zeros((n, len(REPORT_COLUMNS)))
        self.rows[:, _POS] = home
        self.rows[:, _STATE] = state
        self.rows[:, _BATTERY] = 100.0
        self.rows[:, _RECEIVED] = -1
        self.rows[:, _COMPLETED] = -1
        self.in_air: deque[_TelemetryBatch] = deque()

    pos = property(lambda self: self.rows[:, _POS])
    vel = property(lambda self: self.rows[:, _VEL])
    state = property(lambda self: self.rows[:, _STATE])
    battery_pct = property(lambda self: self.rows[:, _BATTERY])
    received_seq = property(lambda self: self.rows[:, _RECEIVED])
    completed_seq = property(lambda self: self.rows[:, _COMPLETED])
    sampled_s = property(lambda self: self.rows[:, _SAMPLED])

    def receive(self, t_s: float) -> np.ndarray:
        """Take in every report that has arrived by ``t_s``; returns the drones heard from (each
        once; the board keeps a drone's latest report)."""
        heard, spans = [], []  # ids, and the range of drones each part comes from
        while self.in_air:
            batch = self.in_air[0]
            if batch.next_arrival_s > t_s:
                break
            lo = batch.done
            hi = int(batch.arrive_s.searchsorted(t_s, "right"))
            spans.append((batch.first + lo, batch.first + hi))
            if batch.all_ok:
                self.rows[batch.first + lo:batch.first + hi] = batch.rows[lo:hi]
                heard.append(np.arange(batch.first + lo, batch.first + hi))
            else:
                ok = batch.ok[lo:hi]
                ids = np.arange(batch.first + lo, batch.first + hi)[ok]
                self.rows[ids] = batch.rows[lo:hi][ok]
                heard.append(ids)
            batch.done = hi
            if hi < batch.arrive_s.size:
                batch.next_arrival_s = float(batch.arrive_s[hi])
                break
            self.in_air.popleft()
        if not heard:
            return np.empty(0, dtype=np.intp)
        if len(heard) == 1:
            return heard[0]
        spans = sorted(spans)
        if all(a[1] <= b[0] for a, b in itertools.pairwise(spans)):  # runs of distinct drones
            return np.concatenate(heard)
        return np.unique(np.concatenate(heard))  # reports of more than one frame


class TdmaLink:
    """The radio: slot schedule, losses, telemetry, per-drone statistics and silence timers."""

    def __init__(self, config: LinkConfig, n: int, rng: np.random.Generator,
                 home: np.ndarray, initial_state: np.ndarray) -> None:
        self.config = config
        self.n = n
        self.latency_s = config.latency_s
        self.schedule = TdmaSchedule(n, config.slot_s)
        self.channel = LossChannel(config, n, rng)
        self.board = TelemetryBoard(home, initial_state)
        #: velocity setpoints streamed from the ground (:mod:`server.sim.streaming`)
        self.stream = SetpointStream(n, config.latency_s)
        #: show time at which each drone last heard the ground station (beacon or command)
        self.last_heard_s = np.zeros(n)
        self.counts = {name: np.zeros(n, dtype=np.int64)
                       for name in ("sent", "delivered", "lost", "resent", "failed",
                                    *TELEMETRY_STATS)}
        self.latency_sum_s = np.zeros(n)
        self._in_air: deque[CommandPacket] = deque()
        self._received_by_s = -math.inf  # every report that arrived by then has been received
        self._slot_offsets_s = np.arange(n) * config.slot_s  # drone slots after a run's first

    @property
    def frame_s(self) -> float:
        return self.schedule.frame_s

    def exchange(self, t0_s: float, t1_s: float, drones: TelemetrySource,
                 station: Station) -> None:
        """Run every slot that begins in ``[t0_s, t1_s)``: beacons, commands, telemetry."""
        for run in self.schedule.runs(t0_s, t1_s):
            start_s = run.first_slot_s if run.beacon_s is None else run.beacon_s
            self.receive(start_s, station)  # acks due before these slots count in them
            if run.beacon_s is not None:
                self._beacon(run.beacon_s)
            if run.stop > run.first:
                self._drone_slots(run, drones, station)
        self.receive(t1_s, station)

    def receive(self, t_s: float, station: Station) -> None:
        """Hand the telemetry that has arrived by ``t_s`` to the ground station."""
        self._received_by_s = max(self._received_by_s, t_s)
        in_air = self.board.in_air
        if not in_air or in_air[0].next_arrival_s > t_s:
            return  # the usual case before a command is sent: nothing new
        heard = self.board.receive(t_s)
        if heard.size:
            station.heard(heard, t_s)

    def _beacon(self, t_s: float) -> None:
        if self.channel.loss_prob == 0.0:
            self.last_heard_s.fill(t_s + self.latency_s)
        else:
            self.last_heard_s[~self.channel.lost(slice(None))] = t_s + self.latency_s

    def _drone_slots(self, run: SlotRun, drones: TelemetrySource, station: Station) -> None:
        sl = slice(run.first, run.stop)
        k = run.stop - run.first
        slot_s = run.first_slot_s + self._slot_offsets_s[:k]
        lossy = self.channel.loss_prob > 0.0
        down_lost = self.channel.lost(sl) if lossy else None
        up_lost = self.channel.lost(sl) if lossy else None
        rows = np.empty((k, len(REPORT_COLUMNS)))
        drones.report(sl, rows)
        rows[:, _SAMPLED] = slot_s
        if station.has_queued:
            ready = np.flatnonzero(station.ready[sl])
            if ready.size:
                self._send(run.first, ready, slot_s, down_lost, rows, station)
        if self.stream.any_pending:  # a velocity setpoint rides the slot's downlink packet
            self.stream.send(run.first, run.stop, slot_s, down_lost)
        self.counts["telemetry_sent"][sl] += 1
        all_ok = not (lossy and up_lost.any())
        if not all_ok:
            self.counts["telemetry_lost"][sl] += up_lost
            self.counts["lost"][sl] += up_lost
        arrive_s = slot_s + self.latency_s
        self.board.in_air.append(_TelemetryBatch(
            run.first, arrive_s, None if all_ok else ~up_lost, rows, all_ok, float(arrive_s[0])))

    def _send(self, first: int, ready: np.ndarray, slot_s: np.ndarray,
              lost: np.ndarray | None, reports: np.ndarray, station: Station) -> None:
        """The ground station's packets in the slots of drones ``first + ready`` (slot times
        ``slot_s`` and losses ``lost`` of the whole run); ``reports`` are the replies."""
        sent, resent, packets = [], [], []
        expected_report_s = self.latency_s - self.frame_s + _EPS_TIME_S
        for j, t_s in zip(ready.tolist(), slot_s[ready].tolist(), strict=True):
            drone = first + j
            if t_s + expected_report_s > self._received_by_s:
                # the drone's report from its last slot (an acknowledgement) may be due by now:
                # it counts in this slot
                self.receive(t_s, station)
            if not station.ready[drone]:  # acknowledged by a report received since the run began
                continue
            packet = station.transmit(drone, t_s)
            if packet is None:
                continue
            packet.arrive_s = t_s + self.latency_s
            packet.lost = lost is not None and bool(lost[j])
            sent.append(j)
            if packet.attempt > 1:
                resent.append(j)
            packets.append(packet)
        if not packets:
            return
        self._in_air.extend(packets)
        sent = np.array(sent)
        counts = self.counts
        counts["sent"][first + sent] += 1
        if resent:
            counts["resent"][first + np.array(resent)] += 1
        if lost is not None:
            lost_now = lost[sent]
            counts["lost"][first + sent[lost_now]] += 1
            sent = sent[~lost_now]
        # the reply in the same slot acknowledges what arrived
        seqs = np.array([p.seq for p in packets if not p.lost], dtype=np.float64)
        np.maximum(reports[sent, _RECEIVED], seqs, out=seqs)
        reports[sent, _RECEIVED] = seqs

    def arrivals(self, t_s: float) -> list[CommandPacket]:
        """Command packets that have reached (or been lost on the way to) drones by ``t_s``.

        Lost packets are returned too (with ``lost=True``) so the caller can record them.
        """
        out = []
        while self._in_air and self._in_air[0].arrive_s <= t_s:
            out.append(self._in_air.popleft())
        return out

    def note_heard(self, drones: np.ndarray, t_s: np.ndarray) -> None:
        """``drones`` (k,) received command packets at ``t_s`` (k,): their silence timers
        restart (a drone may appear more than once)."""
        np.maximum.at(self.last_heard_s, drones, t_s)

    def note_delivered(self, drones: np.ndarray, waited_s: np.ndarray) -> None:
        """Commands reached ``drones`` (k,) for the first time, ``waited_s`` (k,) after their
        submission (a drone may appear more than once)."""
        np.add.at(self.counts["delivered"], drones, 1)
        np.add.at(self.latency_sum_s, drones, waited_s)

    def note_failed(self, drone: int) -> None:
        self.counts["failed"][drone] += 1

    @property
    def idle(self) -> bool:
        """No command packet is still in the air."""
        return not self._in_air

    def statistics(self) -> dict[str, np.ndarray]:
        """Per-drone statistics (N,): ``planner.recording.LINK_STATS`` plus telemetry counts."""
        delivered = self.counts["delivered"]
        mean = np.divide(self.latency_sum_s, delivered, out=np.zeros(self.n),
                         where=delivered > 0)
        return {**{k: v.copy() for k, v in self.counts.items()}, "latency_mean_s": mean}
