"""Fly through a bad radio link: commands are resent, telemetry goes stale, some get lost.

    showlab run examples/lossy_link.py --drones 4 --loss 0.3
"""

from client_api import LinkLostError, current_show

show = current_show()
drones = [show.connect(i) for i in range(show.n_drones)]


def send_with_retry(command, *args, attempts=5, **kwargs):
    """Re-issue a command the link could not deliver (after its own retries)."""
    for attempt in range(1, attempts + 1):
        try:
            return command(*args, **kwargs)
        except LinkLostError as exc:
            print(f"link lost (attempt {attempt}): {exc}")
    raise LinkLostError(f"gave up after {attempts} attempts")


for d in drones:
    send_with_retry(d.takeoff, 2.0)
for step in range(1, 4):  # climb one metre at a time, one drone after another
    for d in drones:
        x, y, z = d.get_position()
        send_with_retry(d.goto, x, y, 2.0 + step, speed=1.5)
        t = d.get_telemetry()
        print(f"drone {d.id}: reported {t.position_m} ({t.age_s * 1000:.0f} ms old)")
for d in drones:
    send_with_retry(d.land)
