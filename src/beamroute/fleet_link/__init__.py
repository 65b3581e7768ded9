"""The fleet link: plans of ``beamroute serve`` carried onto the floor over VDA 5050 2.1 on
MQTT, and the virtual fleet of ``beamroute fleet-sim`` (``docs/fleet_link.md``).

* :mod:`.wire` — broker addresses, topics, time stamps, the official schemas of the messages;
* :mod:`.bus` — one MQTT connection (paho-mqtt in a thread): reconnects, resubscribes;
* :mod:`.release` — the release rule (how far each vehicle's base reaches now) and order updates;
* :mod:`.hold` — the services a vehicle lost by its connection keeps until the wire says;
* :mod:`.persist` — a live plan's link state in the database (a restart resumes it);
* :mod:`.link` — the service side: live plans, dispatch, state → events, re-plans on the wire;
* :mod:`.sim` — the virtual AGVs.
"""
