"""Open nbgrader's formgrader on the course: manual grading, the gradebook and the submissions in
the browser (`make formgrader`).

    python instructor/formgrader.py                  # http://localhost:8890/formgrader, opened in the browser
    python instructor/formgrader.py --port 9000 --no-browser

A Jupyter server started in the course root, with nbgrader's formgrader server extension, so that
it reads the course's nbgrader_config.py (the formgrader loads it from the folder it starts in;
nbgrader's Python API does not, which is why the scripts load it themselves: instructor/common.py
`load_config`) and shows the course's gradebook, grading/gradebook.db, the one the scripts write.
Its exchange (nbgrader's release/collect through a shared folder, which this course does not use:
instructor/collect.py files the submissions) is grading/exchange/, made here, so nbgrader finds a
writable exchange instead of logging "CRITICAL ... Unwritable directory ... exchange" at every
request (its default, /usr/local/share/nbgrader/exchange, does not exist here).

Manual grades given in the formgrader are the same fields instructor/manual_grade.py writes; a
regrade of the same submission keeps them (instructor/grade_class.py). The formgrader does not take
the instructor lock: do not run grade_class.py while grading by hand. Stop it with Ctrl-C.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from instructor.common import ROOT
from instructor.grading_paths import grading_dir

DEFAULT_PORT = 8890


def exchange_dir(root: Path = ROOT) -> Path:
    """grading/exchange/: the formgrader's nbgrader exchange (made when missing)."""
    folder = grading_dir(root) / "exchange"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def server_command(root: Path = ROOT, port: int = DEFAULT_PORT, open_browser: bool = True,
                   token: str | None = None) -> list[str]:
    """The command that serves the formgrader of the course at `root` (run from `root`)."""
    root = Path(root).resolve()
    jupyter = Path(sys.executable).parent / "jupyter"
    command = [str(jupyter) if jupyter.exists() else "jupyter", "server",
               f"--ServerApp.root_dir={root}", f"--ServerApp.port={port}", "--ServerApp.port_retries=0",
               "--ServerApp.default_url=/formgrader",
               f"--ServerApp.open_browser={open_browser}",
               '--ServerApp.jpserver_extensions={"nbgrader.server_extensions.formgrader": True}',
               f"--Exchange.root={exchange_dir(root)}"]
    if token is not None:
        command.append(f"--IdentityProvider.token={token}")
    if os.geteuid() == 0:
        command.append("--allow-root")
    return command


def main(argv=None, root: Path = ROOT) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"the server's port (default {DEFAULT_PORT})")
    parser.add_argument("--no-browser", action="store_true", help="do not open a browser (the URL is printed)")
    parser.add_argument("--token", help="the server's token (default: a new one, printed in the URL)")
    args = parser.parse_args(argv)
    command = server_command(root, args.port, not args.no_browser, args.token)
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    print(f"formgrader of {root} at http://localhost:{args.port}/formgrader (Ctrl-C stops it)", flush=True)
    os.chdir(root)                       # the formgrader reads nbgrader_config.py from where it starts
    os.execvpe(command[0], command, env)     # this process becomes the server: its pid, its Ctrl-C


if __name__ == "__main__":
    sys.exit(main())
