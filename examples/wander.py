"""A 20-line client: wander a Pioneer with its sonars, stop at the finish (aisd must be running).

    aisd serve --robot pioneer --world W1 --lockstep &
    python examples/wander.py tcp/127.0.0.1:7447
"""

import sys

from ais.client import PlayerClient, Position2dProxy, SonarProxy

with PlayerClient(sys.argv[1] if len(sys.argv) > 1 else "tcp/127.0.0.1:7447") as client:
    pos = Position2dProxy(client, robot="pioneer")
    sonar = SonarProxy(client, robot="pioneer")
    pos.take_control()  # one controller per base; in lockstep the controller steps the world
    for _ in range(600):  # 60 s at the world's 0.1 s period
        client.read()  # lockstep: steps the world one period; real time: waits for it
        left, right = min(sonar.ranges[0:4]), min(sonar.ranges[4:8])
        if min(left, right) < 0.5:  # [m] turn away from the nearer side
            pos.set_speed(0.0, 0.6 if right < left else -0.6)
        else:
            pos.set_speed(0.4, 0.0)  # [m/s], [rad/s]
    pos.set_speed(0.0, 0.0)
    print(f"pose ({pos.x:.2f} m, {pos.y:.2f} m, {pos.yaw:.2f} rad) at t = {client.time_s:.1f} s")
