"""The Pioneer over P2OS/ARCOS: packet framing, SIPs, the client link, the hosted driver and an emulated robot."""
