"""``aisc view``: a web page that draws the world, the robots, their sensors and the
controller's state, live from a server or from a recording (aiohttp, a WebSocket, Canvas)."""
