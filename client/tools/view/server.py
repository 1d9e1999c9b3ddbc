"""The page's HTTP and WebSocket server (aiohttp), on a thread of its own.

``/`` is the page, ``/view.js`` its script (package data), ``/ws`` the WebSocket. Live: one
broadcaster sends every page the newest frame at most 30 times a second, with the trail
points since the last send; a page that connects gets the world and the whole trail first.
Recording: each page has its own play head (play, pause, seek, speed from the page).
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

from aiohttp import WSMsgType, web

from ais.client.bus import server_bus
from ais.client.tools.view.sources import LiveSource, RecordingSource

SEND_HZ = 30.0
_STATIC = resources.files("ais.client.tools.view") / "static"


def _dumps(msg: dict[str, Any]) -> str:
    return json.dumps(msg, separators=(",", ":"), allow_nan=False, default=str)


class ViewServer:
    """Serves the page for a LiveSource or a RecordingSource at http://host:port/."""

    def __init__(self, source: LiveSource | RecordingSource, *, host: str = "127.0.0.1", port: int = 8080) -> None:
        self.source = source
        self.host = host
        self.port = port
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ready = threading.Event()
        self._stopped: asyncio.Event | None = None
        self._error: BaseException | None = None
        self._clients: set[web.WebSocketResponse] = set()
        self._thread = threading.Thread(target=self._main, name="aisc-view-http", daemon=True)

    @property
    def url(self) -> str:
        """The page's address."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"http://{host}:{self.port}/"

    def start(self) -> "ViewServer":
        """Start serving; returns once the port is bound (raises OSError if it cannot be)."""
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            raise OSError(f"--host {self.host} --port {self.port}: {self._error}") from None
        return self

    def stop(self) -> None:
        """Close every page's socket and stop serving."""
        if self._loop is not None and self._stopped is not None:
            self._loop.call_soon_threadsafe(self._stopped.set)
        self._thread.join(10)

    # ---- the event loop --------------------------------------------------------------------

    def _main(self) -> None:
        try:
            asyncio.run(self._serve())
        except BaseException as exc:  # reported by start()
            self._error = exc
            self._ready.set()

    async def _serve(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stopped = asyncio.Event()
        app = web.Application()
        app.router.add_get("/", self._page)
        app.router.add_get("/view.js", self._script)
        app.router.add_get("/ws", self._socket)
        app.router.add_get("/favicon.ico", self._no_icon)
        runner = web.AppRunner(app, access_log=None)
        await runner.setup()
        try:
            site = web.TCPSite(runner, self.host, self.port)
            await site.start()
            self.port = runner.addresses[0][1]  # the port bound (if 0 was asked)
            self._ready.set()
            tasks = [asyncio.create_task(self._broadcast())] if isinstance(self.source, LiveSource) else []
            await self._stopped.wait()
            for t in tasks:
                t.cancel()
            for ws in list(self._clients):
                await ws.close()
        finally:
            await runner.cleanup()

    async def _page(self, _request: web.Request) -> web.Response:
        return web.Response(text=(_STATIC / "index.html").read_text(), content_type="text/html")

    async def _no_icon(self, _request: web.Request) -> web.Response:
        return web.Response(status=204)

    async def _script(self, _request: web.Request) -> web.Response:
        return web.Response(text=(_STATIC / "view.js").read_text(), content_type="application/javascript")

    async def _socket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=20)
        await ws.prepare(request)
        self._clients.add(ws)
        try:
            if isinstance(self.source, LiveSource):
                await self._live_page(ws)
            else:
                await self._recording_page(ws, self.source)
        finally:
            self._clients.discard(ws)
        return ws

    # ---- live ----------------------------------------------------------------------------

    async def _live_page(self, ws: web.WebSocketResponse) -> None:
        src = self.source
        assert isinstance(src, LiveSource)
        first = None
        while first is None and not ws.closed:
            first = src.initial()
            if first is None:
                await asyncio.sleep(0.05)
        if first is not None:
            world, frame = first
            await ws.send_str(_dumps(world))
            if frame is not None:  # a lockstep world may not move again for a while
                await ws.send_str(_dumps({**frame, "trail": {}}))
        async for _ in ws:  # the page sends nothing live; keep the socket until it closes
            pass

    async def _broadcast(self) -> None:
        src = self.source
        assert isinstance(src, LiveSource)
        period = 1.0 / SEND_HZ
        while True:
            await asyncio.sleep(period)
            world, frame = src.take()
            for msg in (world, frame):
                if msg is None:
                    continue
                text = _dumps(msg)
                for ws in list(self._clients):
                    if not ws.closed:
                        try:
                            await ws.send_str(text)
                        except ConnectionError:
                            pass  # the page went away; its handler cleans up

    # ---- recording -----------------------------------------------------------------------

    async def _recording_page(self, ws: web.WebSocketResponse, rec: RecordingSource) -> None:
        head = {"playing": True, "t": 0.0, "speed": 1.0, "dirty": True}
        shown = {"index": -1, "world": -1}

        async def control() -> None:
            async for msg in ws:
                if msg.type != WSMsgType.TEXT:
                    continue
                try:
                    cmd = json.loads(msg.data)
                except ValueError:
                    continue
                what = cmd.get("cmd")
                if what == "play":
                    if head["t"] >= rec.duration_s:
                        head["t"] = 0.0
                    head["playing"] = True
                elif what == "pause":
                    head["playing"] = False
                elif what == "seek":
                    head["t"] = min(max(float(cmd.get("t", 0.0)), 0.0), rec.duration_s)
                elif what == "speed":
                    head["speed"] = min(max(float(cmd.get("x", 1.0)), 0.01), 1000.0)
                head["dirty"] = True

        reader = asyncio.create_task(control())
        try:
            last = time.monotonic()
            while not ws.closed and not reader.done():
                now = time.monotonic()
                if head["playing"]:
                    head["t"] = min(head["t"] + (now - last) * head["speed"], rec.duration_s)
                    if head["t"] >= rec.duration_s:
                        head["playing"] = False
                        head["dirty"] = True
                last = now
                i = rec.index_at(head["t"])
                if rec.world_index(i) != shown["world"]:
                    shown["world"] = rec.world_index(i)
                    await ws.send_str(_dumps(rec.world(i)))
                if i != shown["index"] or head["dirty"]:
                    shown["index"] = i
                    head["dirty"] = False
                    frame = rec.frame(i)
                    frame.update(play_t=head["t"], playing=head["playing"], speed=head["speed"])
                    await ws.send_str(_dumps(frame))
                await asyncio.sleep(1.0 / SEND_HZ)
        except ConnectionError:
            pass  # the page went away
        finally:
            reader.cancel()


def serve_view(*, recording: Path | None, connect: str, prefix: str, timeout_s: float, host: str, port: int,
               say: Callable[[str], None], config_file: Path | None = None) -> None:
    """``aisc view``: serve until Ctrl-C (KeyboardInterrupt propagates after cleaning up)."""
    bus = None
    if recording is not None:
        source: LiveSource | RecordingSource = RecordingSource(recording)
        what = f"recording {recording} ({source.duration_s:.1f} s, {len(source.times)} steps)"
    else:
        bus = server_bus(connect, prefix=prefix, timeout_s=timeout_s, config_file=config_file)
        source = LiveSource(bus)
        what = f"live from {connect}"
    server = ViewServer(source, host=host, port=port)
    try:
        server.start()
        say(f"aisc view: {what} at {server.url} (Ctrl-C to stop)")
        while True:
            time.sleep(3600)
    finally:
        server.stop()
        if isinstance(source, LiveSource):
            source.close()
        if bus is not None:
            bus.close()
