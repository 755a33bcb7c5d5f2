"""Sweeps sent to Slurm by the server (executor "slurm"), for tests/slurm/run.sh.

  server_sweeps.py URL WORK table          the spec of WORK/spec.json over REST: its table equals
                                           `clausal sweep run`'s (WORK/local.json)
  server_sweeps.py URL WORK cancel         a long sweep is cancelled: scancel empties its job
  server_sweeps.py URL WORK submit         starts a sweep and prints {"sweep", "job"} once a task runs
  server_sweeps.py URL WORK after-restart I that sweep, after a restart during which task I was
                                           cancelled on the cluster: the same job finished, I failed
                                           with its log's tail, nothing was submitted twice
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any, Callable

WAIT_S = 600.0


def call(url: str, method: str = "GET", body: Any = None) -> Any:
    """One JSON request; raises on any status but 2xx."""
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(
        url, data=data, method=method, headers={"content-type": "application/json"}
    )
    with urllib.request.urlopen(request, timeout=60) as response:
        return json.loads(response.read() or b"null")


def wait_for(url: str, sweep: str, done: Callable[[dict[str, Any]], bool], what: str) -> Any:
    """Polls the sweep until `done(sweep)` holds (bounded by WAIT_S)."""
    deadline = time.monotonic() + WAIT_S
    while True:
        state: dict[str, Any] = call(f"{url}/v1/sweeps/{sweep}")
        if done(state):
            return state
        if time.monotonic() > deadline:
            raise SystemExit(f"timed out waiting for {what}: {json.dumps(state)[:600]}")
        time.sleep(0.2)


def squeue(job: str) -> list[str]:
    """The job's array tasks still queued or running."""
    out = subprocess.run(["squeue", "-h", "-r", "-j", job, "-o", "%i %T"],
                         capture_output=True, text=True, check=False).stdout
    return [line for line in out.splitlines() if line.strip()]


def table(t: dict[str, Any]) -> list[tuple[Any, ...]]:
    """A results table without wall-clock columns."""
    return [(r["setting"], r["seeds_done"], r["mean_return"], r["std_return"], r["win_rate"],
             r["steps"], r["returns"]) for r in t["rows"]]


def spec(work: Path, name: str, steps: int | None = None) -> dict[str, Any]:
    """WORK/spec.json on the Slurm executor, renamed, optionally with another budget."""
    s: dict[str, Any] = json.loads((work / "spec.json").read_text())
    s["name"] = name
    s["executor"] = "slurm"
    if steps is not None:
        s["budget"] = {"steps": steps}
    return s


def submitted_until_running(url: str, body: dict[str, Any]) -> tuple[str, str]:
    """Starts a sweep; returns (sweep, job) once one of its tasks runs."""
    sweep = call(f"{url}/v1/sweeps", "POST", body)
    assert sweep["cluster"]["job"], sweep
    assert all(t["state"] == "submitted" for t in sweep["trials"]), sweep["trials"]
    job: str = sweep["cluster"]["job"]
    deadline = time.monotonic() + WAIT_S
    while not any(line.endswith("RUNNING") for line in squeue(job)):
        if time.monotonic() > deadline:
            raise SystemExit(f"no task of job {job} ever ran")
        time.sleep(0.1)
    return sweep["id"], job


def check_table(url: str, work: Path) -> None:
    local = json.loads((work / "local.json").read_text())
    sweep = call(f"{url}/v1/sweeps", "POST", spec(work, "server-slurm"))
    assert sweep["cluster"]["dir"].startswith(str(work / "sweeps")), sweep["cluster"]
    done = wait_for(url, sweep["id"], lambda s: s["status"] != "running", "the sweep's end")
    assert done["status"] == "finished", done
    assert done["progress"]["done"] == 6 and done["progress"]["failed"] == 0, done["progress"]
    assert table(done["table"]) == table(local), (table(done["table"]), table(local))
    assert done["table"]["best"] == local["best"]
    print(f"slurm: a sweep sent over REST ran as array job {done['cluster']['job']}; "
          "its table equals `clausal sweep run`'s")
    try:
        call(f"{url}/v1/sweeps", "POST", {**spec(work, "kept"), "keep_agents": True})
        raise SystemExit("keep_agents with the slurm executor was accepted")
    except urllib.error.HTTPError as e:
        assert e.code == 422, e.code
        assert json.load(e)["error"]["code"] == "executor_unavailable"


def check_cancel(url: str, work: Path) -> None:
    sweep, job = submitted_until_running(url, spec(work, "cancelled", steps=5_000_000))
    call(f"{url}/v1/sweeps/{sweep}/cancel", "POST", {})
    done = wait_for(url, sweep, lambda s: s["status"] != "running", "the cancel")
    assert done["status"] == "cancelled", done
    assert all(t["state"] == "cancelled" for t in done["trials"]), done["trials"]
    deadline = time.monotonic() + 60
    while squeue(job):
        if time.monotonic() > deadline:
            raise SystemExit(f"scancel left tasks of {job}: {squeue(job)}")
        time.sleep(0.1)
    print(f"slurm: cancelling the sweep scancelled array job {job}; every trial is cancelled")


def submit(url: str, work: Path) -> None:
    sweep, job = submitted_until_running(url, spec(work, "restarted", steps=60_000))
    print(json.dumps({"sweep": sweep, "job": job}))


def check_after_restart(url: str, work: Path, victim: int) -> None:
    first = json.loads((work / "restart.json").read_text())
    done = wait_for(url, first["sweep"], lambda s: s["status"] != "running", "the sweep's end")
    assert done["status"] == "finished", done
    assert done["cluster"]["job"] == first["job"], (done["cluster"], first)
    outcomes = {t["index"]: t["result"]["outcome"] for t in done["trials"]}
    assert outcomes == {i: ("failed" if i == victim else "finished") for i in range(6)}, outcomes
    reason = done["trials"][victim]["result"]["reason"]
    assert f"array task {first['job']}_{victim} ended" in reason and "log tail:" in reason, reason
    logs = sorted(p.name for p in Path(done["cluster"]["dir"], "logs").iterdir())
    assert all(name.startswith(f"{first['job']}_") for name in logs), logs
    print(f"slurm: after the restart the server followed job {first['job']} to the end without "
          f"submitting again; trial {victim} failed: {reason.splitlines()[0]}")


def main(argv: list[str]) -> None:
    if len(argv) < 4:
        raise SystemExit(__doc__)
    url, work, mode = argv[1], Path(argv[2]), argv[3]
    if mode == "table":
        check_table(url, work)
    elif mode == "cancel":
        check_cancel(url, work)
    elif mode == "submit":
        submit(url, work)
    elif mode == "after-restart" and len(argv) == 5:
        check_after_restart(url, work, int(argv[4]))
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    main(sys.argv)
