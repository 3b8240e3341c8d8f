"""``drone.sense()`` for large fleets: CPU time per reading, and where it goes.

A fleet of N drones (100 and 400) hovers on its home grid (2.5 m apart, so each drone sees
tens of neighbours within the 10 m sensor radius). Measured per reading, CPU time
(``time.process_time``), median of ``--repeat`` runs:

* ``engine_all``: ``Engine.sense(all ids)``, what an on-board tick asks (read + wire objects);
* ``read``: the numpy reading alone (``Sensors.read``), the floor of the above;
* ``drone_sense``: N calls of ``drone.sense()`` through the local transport;
* ``json_roundtrip``: a reading to JSON and back (what the pipe and network transports add);
* ``neighbours``: iterating ``reading.neighbours`` and touching each record's fields.

``baseline_engine_all`` is the same fleet's ``engine_all`` with the wire objects built as one
pydantic model per neighbour (the previous ``to_wire``, kept here only to measure against),
in the same run. Prints JSON lines ``{"case", "drones", "neighbours_per_drone",
"us_per_reading"}``. Usage: python -m bench.sense [--repeat R]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from pydantic import BaseModel, ConfigDict

from client_api.protocol import SensorReading, Vec3
from client_api.show import Show
from server.sim.sensing import Readings, to_wire


class _OldNeighbour(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")
    id: int
    position_m: Vec3
    velocity_mps: Vec3
    distance_m: float


def baseline_to_wire(ids: np.ndarray, r: Readings) -> list[list[_OldNeighbour]]:
    """The neighbours as the previous wire form built them: one validated model each."""
    rows = np.split(np.arange(r.observer.size), np.searchsorted(r.observer, np.arange(1, ids.size)))
    pos, vel, dist = r.rel_pos_m.tolist(), r.rel_vel_mps.tolist(), r.distance_m.tolist()
    nbr = r.neighbour.tolist()
    return [[_OldNeighbour(id=nbr[k], position_m=tuple(pos[k]), velocity_mps=tuple(vel[k]),
                           distance_m=dist[k]) for k in rows_i.tolist()] for rows_i in rows]


def cpu_us(fn, calls: int, repeat: int) -> float:
    """Median CPU microseconds per call over ``repeat`` runs of ``fn`` (which makes ``calls``)."""
    runs = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        runs.append((time.process_time() - t0) * 1e6 / calls)
    return statistics.median(runs)


def fleet(n: int) -> Show:
    show = Show.local(n_drones=n, seed=1, fidelity="kinematic", grid_spacing_m=2.5)
    drones = [show.connect(i) for i in range(n)]
    with show.parallel():
        for d in drones:
            d.takeoff(5.0)
    return show


def measure(n: int, repeat: int) -> list[dict]:
    show = fleet(n)
    engine = show.transport.engine
    drones = [show.connect(i) for i in range(n)]
    ids = np.arange(n)
    sensors = engine.sensors
    radius = np.full(n, engine.config.sensor.radius_m)

    def read() -> Readings:
        return sensors.read(ids, radius, lambda p: engine.closest_obstacle(p, sensors.sampled_s))

    readings = engine.sense(ids)
    per = float(np.mean([len(r.neighbour_ids) for r in readings]))
    wire = [r.model_dump_json() for r in readings]

    def touch() -> None:
        """Read every record, each time built afresh (the first read of a reading builds
        them; a cached list would measure nothing)."""
        for r in readings:
            r.__dict__.pop("neighbours", None)
            for nb in r.neighbours:
                _ = (nb.id, nb.position_m, nb.velocity_mps, nb.distance_m)

    cases = {
        "engine_all": (lambda: engine.sense(ids), n),
        "baseline_engine_all": (lambda: baseline_to_wire(ids, read()), n),
        "read": (read, n),
        "to_wire": (lambda: to_wire(ids, read(), engine.time_s), n),
        "drone_sense": (lambda: [d.sense() for d in drones], n),
        "json_roundtrip": (lambda: [SensorReading.model_validate_json(w) for w in wire], n),
        "neighbours": (touch, n),
    }
    out = []
    for case, (fn, calls) in cases.items():
        out.append({"case": case, "drones": n, "neighbours_per_drone": round(per, 1),
                    "us_per_reading": round(cpu_us(fn, calls, repeat), 2)})
    show.finish()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--drones", type=int, nargs="+", default=[100, 400])
    args = parser.parse_args()
    for n in args.drones:
        rows = measure(n, args.repeat)
        for row in rows:
            print(json.dumps(row), flush=True)
        by = {r["case"]: r["us_per_reading"] for r in rows}
        print(json.dumps({"case": "speedup_engine_all", "drones": n,
                          "ratio": round(by["baseline_engine_all"] / by["engine_all"], 2)}),
              flush=True)


if __name__ == "__main__":
    main()
