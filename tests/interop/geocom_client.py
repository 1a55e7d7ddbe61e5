"""geocompy (a real third-party GeoCOM client) against the fake scanner.

    geocom_client.py HOST PORT CHECKSUM(0|1)

Prints a JSON object of what the instrument answered. Exits non-zero when
any call fails.
"""
import json
import sys

from geocompy.communication import open_socket
from geocompy.geo import GeoCom


def ok(response):
    if response.error != 0 and int(response.error) != 0:
        raise SystemExit(f"{response.rpcname}: error {response.error!r}")
    return response.params


def main():
    host, port, checksum = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "1"
    with open_socket(host, port, "tcp", timeout=10) as conn:
        tps = GeoCom(conn, checksum=checksum)
        out = {
            "name": ok(tps.csv.get_instrument_name()),
            "serial": ok(tps.csv.get_serial_number()),
            "precision": ok(tps.com.get_double_precision()),
            "geocom": list(ok(tps.com.get_geocom_version())),
        }
        ok(tps.com.nullprocess())
        hz, v = ok(tps.tmc.get_angle())
        ok(tps.aut.turn_to(0.3, 1.4))
        ok(tps.tmc.do_measurement())
        hz, v, dist = ok(tps.tmc.get_simple_measurement())
        station, hi = ok(tps.tmc.get_station())
        coord = ok(tps.tmc.get_coordinate())[0]
        out.update({
            "hz": float(hz), "v": float(v), "distance": dist,
            "station": [station.x, station.y, station.z], "hi": hi,
            "coordinate": [coord.x, coord.y, coord.z],
        })
        print(json.dumps(out))


main()
