"""Browser viewer (viser): live missions, replay of run directories, HTML recordings.

The only package that imports viser. ``serve`` is what ``uuv-sim view`` calls.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..paths import default_scenario
from ..scenario import Scenario, load_scenario
from .app import ViewerApp, check_port_free
from .errors import ViewerError
from .recording import write_html_recording

__all__ = ["ViewerApp", "ViewerError", "check_port_free", "serve", "write_html_recording"]


def serve(
    target: Scenario | str | Path | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    block: bool = True,
) -> ViewerApp:
    """Serve a scenario (object or TOML file) or a run directory until Ctrl-C.

    ``target`` None: the bundled paper mission. A directory is a run directory (replay).
    Prints the URL. With ``block=False`` returns the running app instead.
    """
    if target is None:
        target = default_scenario()
    if isinstance(target, Scenario):
        app = ViewerApp(target, host=host, port=port)
    else:
        p = Path(target)
        if p.is_dir():
            app = ViewerApp(None, host=host, port=port, run_dir=p)
        else:
            app = ViewerApp(load_scenario(p), host=host, port=port)
    print(f"uuv-sim viewer: {app.url}  (Ctrl-C to stop)", flush=True)
    if not block:
        return app
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()
    return app
