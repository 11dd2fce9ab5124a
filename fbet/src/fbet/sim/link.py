"""A radio link between vehicles, as a simulation sees it: every message from a sender to a
receiver is lost with a probability, delayed by a latency plus jitter (so it can overtake another),
queued behind the sender's earlier messages under a bandwidth cap, and lost while either end is in
an outage. No ROS in here: times in, decisions out."""
import heapq

import numpy as np

MAX_BACKLOG_S = 5.0  # a sender's queue longer than this overflows: a radio drops, it does not wait


def parse_outages(text, vehicles):
    """'mav1:60:30 mav0:10:5' -> {vehicle: [(start_s, end_s)]}; ValueError naming a bad entry."""
    outages = {v: [] for v in vehicles}
    for entry in text.split():
        parts = entry.split(":")
        try:
            vehicle, start, length = parts[0], float(parts[1]), float(parts[2])
        except (IndexError, ValueError):
            raise ValueError("~outages: %r is not vehicle:start_s:duration_s" % entry) from None
        if len(parts) != 3 or vehicle not in outages or not (start >= 0.0 and length > 0.0):
            raise ValueError(
                "~outages: %r must be vehicle:start_s:duration_s with a vehicle of %s, start >= 0 and "
                "duration > 0" % (entry, " ".join(vehicles))
            )
        outages[vehicle].append((start, start + length))
    return outages


class Link:
    def __init__(
        self, vehicles, loss=0.0, latency_s=0.0, jitter_s=0.0, bandwidth_Bps=0.0, outages=None, seed=0
    ):
        for name, value in (("loss", loss), ("latency_s", latency_s), ("jitter_s", jitter_s)):
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError("~%s must be finite and >= 0, not %r" % (name, value))
        if loss > 1.0:
            raise ValueError("~loss must be a probability in [0, 1], not %r" % loss)
        if not (np.isfinite(bandwidth_Bps) and bandwidth_Bps >= 0.0):
            raise ValueError("~bandwidth_kBps must be >= 0 (0: no cap), not %r" % bandwidth_Bps)
        self.vehicles = list(vehicles)
        self.loss, self.latency_s, self.jitter_s, self.bandwidth_Bps = (
            loss,
            latency_s,
            jitter_s,
            bandwidth_Bps,
        )
        self.outages = outages or {v: [] for v in self.vehicles}
        self.rng = np.random.default_rng(seed)
        self.busy_until = {v: 0.0 for v in self.vehicles}
        self.queue = []  # (delivery time, order, receiver, message)
        self.order = 0
        self.counts = {"sent": 0, "delivered": 0, "lost": 0, "outage": 0, "overflow": 0}

    def down(self, vehicle, t):
        return any(a <= t < b for a, b in self.outages.get(vehicle, ()))

    def send(self, t, sender, message, size_bytes):
        """A sender's message at t, to every other vehicle, each copy its own fate."""
        start = t
        if self.bandwidth_Bps > 0.0:
            start = max(t, self.busy_until[sender])
            if start - t > MAX_BACKLOG_S:
                self.counts["overflow"] += len(self.vehicles) - 1
                return
            self.busy_until[sender] = start + size_bytes / self.bandwidth_Bps
            start = self.busy_until[sender]
        for receiver in self.vehicles:
            if receiver == sender:
                continue
            self.counts["sent"] += 1
            if self.down(sender, t) or self.down(receiver, t):
                self.counts["outage"] += 1
                continue
            if self.rng.random() < self.loss:
                self.counts["lost"] += 1
                continue
            at = start + self.latency_s + self.rng.uniform(0.0, self.jitter_s)
            heapq.heappush(self.queue, (at, self.order, receiver, message))
            self.order += 1

    def due(self, t):
        """The (receiver, message) pairs whose time has come, in delivery order; a receiver in an
        outage by then loses them."""
        out = []
        while self.queue and self.queue[0][0] <= t:
            at, _, receiver, message = heapq.heappop(self.queue)
            if self.down(receiver, at):
                self.counts["outage"] += 1
                continue
            self.counts["delivered"] += 1
            out.append((receiver, message))
        return out

    def reachable(self, vehicle, t):
        """Whether a request to vehicle (a get_scans for its history) gets through at t."""
        return not self.down(vehicle, t)
