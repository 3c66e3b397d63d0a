"""The fake UR controller outlives the thread that started it, and not its parent process.

The supervisor starts its simulated cell from a worker thread that ends once the cell is up;
``PR_SET_PDEATHSIG`` (what the fake used) fires when that *thread* exits, which killed the
controller under the running cycle."""

import subprocess
import sys
import textwrap
import threading
import time

from sim_fakes.ur5 import FakeURProcess
from tests.process_support import pid_alive

HOST = "127.0.0.62"
WATCH_S = 1.0  # longer than the fake's parent check (0.2 s) and its SIGTERM handling


def test_the_fake_controller_survives_the_end_of_the_thread_that_started_it():
    fake = FakeURProcess(HOST, lifetime_s=30)
    starter = threading.Thread(target=fake.start)
    starter.start()
    starter.join()
    try:
        deadline = time.monotonic() + WATCH_S
        while time.monotonic() < deadline:  # a bounded watch for a death that must not come
            assert fake.proc.poll() is None, f"the fake exited: {fake.log_tail()}"
            assert fake.state()["safety_mode"] == 1
    finally:
        fake.stop()


def test_the_fake_controller_exits_when_its_parent_process_dies():
    parent = textwrap.dedent(f"""
        import sys
        from sim_fakes.ur5 import FakeURProcess
        fake = FakeURProcess({HOST!r}, lifetime_s=30).start()
        print(fake.proc.pid, flush=True)
        sys.stdin.readline()  # until the test kills this process
    """)
    proc = subprocess.Popen([sys.executable, "-c", parent], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        child = int(proc.stdout.readline())
        proc.kill()
        proc.wait(5)
        deadline = time.monotonic() + 5.0
        while pid_alive(child):
            assert time.monotonic() < deadline, "the fake controller outlived its parent by 5 s"
            time.sleep(0.05)  # pacing the poll
    finally:
        proc.kill()
