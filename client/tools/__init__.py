"""Tools on the client library, as Player's playerprint, playerv and writelog/readlog are:
``aisc devices``, ``echo``, ``record``, ``replay`` and ``view``.

They use the library (``ais.client.bus``, ``PlayerClient``) and proto, never zenoh directly.
"""
