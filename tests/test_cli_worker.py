"""``sledyne worker``'s own options, without a broker: the niceness its processes run at and the
refusal of an impossible one. (The worker itself, with Redis, is in test_worker_queue.py.)"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Runs the CLI with Celery's worker_main replaced by a probe that prints the niceness it starts at.
PROBE = """
import os, sys
import worker.celery_app as celery_app
celery_app.app.worker_main = lambda argv: print("nice", os.nice(0), " ".join(argv))
from cli.main import main
sys.exit(main(["worker", *sys.argv[1:]]))
"""


def probe(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", PROBE, *args], cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_worker_processes_yield_to_the_api_by_default():
    base = probe("--concurrency", "1")
    assert base.returncode == 0, base.stderr
    start = int(
        subprocess.run([sys.executable, "-c", "import os; print(os.nice(0))"], capture_output=True, text=True).stdout
    )
    assert base.stdout.split()[:2] == ["nice", str(min(19, start + 10))]
    assert "--concurrency=1" in base.stdout
    own = probe("--concurrency", "1", "--nice", "0")
    assert own.returncode == 0
    assert own.stdout.split()[:2] == ["nice", str(start)]


def test_an_impossible_niceness_is_refused():
    r = probe("--nice", "25")
    assert r.returncode == 2
    assert "--nice must be between 0 and 19" in r.stderr
