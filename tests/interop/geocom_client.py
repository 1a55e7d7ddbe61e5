"""geocompy (a real third-party GeoCOM client) against the fake scanner.

    geocom_client.py tcp HOST PORT CHECKSUM(0|1)
    geocom_client.py serial PATH CHECKSUM(0|1)

Prints a JSON object of what the instrument answered. Exits non-zero when
any call fails.
"""
import json
import sys

from geocompy.communication import open_serial, open_socket
from geocompy.geo import GeoCom


def ok(response):
    if response.error != 0 and int(response.error) != 0:
        raise SystemExit(f"{response.rpcname}: error {response.error!r}")
    return response.params


def main():
    if sys.argv[1] == "serial":
        conn, checksum = open_serial(sys.argv[2], speed=115200, timeout=10), sys.argv[3] == "1"
    else:
        conn, checksum = open_socket(sys.argv[2], int(sys.argv[3]), "tcp", timeout=10), sys.argv[4] == "1"
    with conn:
        tps = GeoCom(conn, checksum=checksum)
        out = {
            "name": ok(tps.csv.get_instrument_name()),
            "serial": ok(tps.csv.get_serial_number()),
            "precision": ok(tps.com.get_double_precision()),
            "geocom": list(ok(tps.com.get_geocom_version())),
        }
        ok(tps.com.nullprocess())
        hz, v = ok(tps.tmc.get_angle())
        ok(tps.aut.turn_to(1.6, 1.4))  # east, where the setup looks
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
