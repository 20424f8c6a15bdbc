"""How long a few seconds of monopod hopping take to simulate (assignment 07).

Runs the course's passive hopper (`course_lib.monopod.passive_controller`, k = 120 N/m,
thrust = 4 cm) for 3 simulated seconds at 1 kHz through `course_lib.simulate`, plus the
hop metrics, and prints the CPU time and its ratio to the simulated time (best of 5).
Run: .venv/bin/python benchmarks/bench_monopod.py
"""

import time

from course_lib import monopod

DURATION = 3.0  # simulated seconds


def main():
    times = []
    for _ in range(5):
        start = time.process_time()
        _, metrics = monopod.run_hop(120.0, 0.04, duration=DURATION)
        times.append(time.process_time() - start)
    best = min(times)
    print(f"monopod hop, {DURATION:.0f} s simulated at 1 kHz: {best:.3f} s CPU = "
          f"{best / DURATION:.3f} x simulated time ({DURATION / best:.0f} x faster than real time); "
          f"apex {metrics['apex']:.3f} m")


if __name__ == "__main__":
    main()
