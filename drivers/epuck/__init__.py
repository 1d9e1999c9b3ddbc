"""The e-puck over its serial protocol (BTcom/SerCom): protocol, client link, hosted driver and an emulated robot."""
