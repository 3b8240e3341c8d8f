"""A script that uses every kind of call: blocking moves, parallel blocks, wait=False handles
polled with done(), telemetry reads, sleep and LEDs — flown embedded and live by the tests."""

from client_api import Show, connect, current_show, parallel, sleep

show: Show = current_show()
drones = [connect(i) for i in range(show.n_drones)]
with parallel():
    for d in drones:
        d.takeoff(2.0 + 0.5 * (d.id % 2))
for d in drones:
    d.set_led(40 * d.id % 256, 200, 255 - 30 * d.id % 256, effect="pulse", period=0.8)
handles = [d.goto(d.get_position()[0] + 2.0, d.get_position()[1], 3.0, speed=3.0, wait=False)
           for d in drones]
while not all(h.done() for h in handles):
    pass
sleep(0.5)
lead = drones[0]
lead.goto(0.0, 4.0, 4.0, speed=2.0, wait=False)
while lead.get_position()[1] < 3.0:
    pass
with parallel():
    for d in drones:
        d.land()
print("flown", round(show.time_s, 3))
