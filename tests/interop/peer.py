"""Third-party peers for fenestra's interop tests: pye57 (libE57Format) and
laspy read what fenestra wrote, and write files for fenestra to read;
IfcOpenShell reads the IFC fenestra wrote.

    peer.py read  FILE          prints {"setups": [{"pose": ..., "points": [[x,y,z,i], ...]}]}
    peer.py write FILE          writes a known scan, prints it in the same form
    peer.py ifc   FILE          prints the IFC file's storeys, walls, openings, fillings and spaces
Points are in the project frame; E57 intensity is written over 0..1 so that
normalising by the file's limits leaves it unchanged.
"""
import json
import sys

import numpy as np


def known_setups():
    """Two setups with poses at survey magnitudes; local points on a grid."""
    out = []
    for k, (heading, t) in enumerate([(0.7, [500100.5, 5000200.25, 310.0]), (-2.2, [500140.0, 5000180.0, 309.5])]):
        n = 40
        i = np.arange(n, dtype=float)
        local = np.stack([2.0 + 0.3 * i, -3.0 + 0.17 * i * (k + 1), 0.4 + 0.07 * i], axis=1)
        c, s = np.cos(heading), np.sin(heading)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        quat = np.array([np.cos(heading / 2), 0.0, 0.0, np.sin(heading / 2)])
        project = local @ rot.T + np.array(t)
        intensity = i / (n - 1)
        out.append(dict(local=local, project=project, intensity=intensity, quat=quat, t=np.array(t)))
    return out


def dump(setups):
    print(json.dumps({"setups": setups}))


def read(path):
    if path.endswith(".e57"):
        import pye57

        e57 = pye57.E57(path)
        setups = []
        for s in range(e57.scan_count):
            header = e57.get_header(s)
            d = e57.read_scan(s, intensity=True, transform=True, ignore_missing_fields=True)
            pts = np.stack([d["cartesianX"], d["cartesianY"], d["cartesianZ"], d["intensity"]], axis=1)
            setups.append({
                "rotation": [float(v) for v in header.rotation],
                "translation": [float(v) for v in header.translation],
                "points": pts.tolist(),
            })
        dump(setups)
    else:
        import laspy

        las = laspy.read(path)
        pts = np.stack([las.x, las.y, las.z, las.intensity / 65535.0], axis=1)
        dump([{"points": pts.tolist()}])


def write(path):
    setups = known_setups()
    if path.endswith(".e57"):
        import pye57

        e57 = pye57.E57(path, mode="w")
        for k, s in enumerate(setups):
            n = len(s["local"])
            # The last point of each setup is flagged invalid: readers skip it.
            invalid = np.zeros(n, dtype=np.int8)
            invalid[-1] = 2
            data = {
                "cartesianX": s["local"][:, 0], "cartesianY": s["local"][:, 1], "cartesianZ": s["local"][:, 2],
                "intensity": s["intensity"], "cartesianInvalidState": invalid,
            }
            e57.write_scan_raw(data, name=f"peer {k}", rotation=s["quat"], translation=s["t"])
        e57.close()
        dump([{"rotation": s["quat"].tolist(), "translation": s["t"].tolist(),
               "points": np.column_stack([s["project"], s["intensity"]])[:-1].tolist()} for s in setups])
    else:
        import laspy

        project = np.concatenate([s["project"] for s in setups])
        intensity = np.concatenate([s["intensity"] for s in setups])
        header = laspy.LasHeader(point_format=0, version="1.4" if path.endswith(".laz") else "1.2")
        header.offsets = np.floor(project.min(axis=0))
        header.scales = np.array([0.0001, 0.0001, 0.0001])
        las = laspy.LasData(header)
        las.x, las.y, las.z = project[:, 0], project[:, 1], project[:, 2]
        las.intensity = np.round(intensity * 65535).astype(np.uint16)
        las.write(path)
        back = np.column_stack([las.x, las.y, las.z, las.intensity / 65535.0])
        dump([{"points": back.tolist()}])


def ifc(path):
    import ifcopenshell
    import ifcopenshell.util.element as element
    import ifcopenshell.validate

    f = ifcopenshell.open(path)
    problems = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(f, problems)

    def storey_of(e):
        container = element.get_container(e) or element.get_aggregate(e)
        return container.Name if container else None

    def psets(e):
        return {k: {n: v for n, v in props.items() if n != "id"} for k, props in element.get_psets(e).items()}

    print(json.dumps({
        "schema": f.schema,
        "problems": [str(p) for p in problems.statements],
        "storeys": [{"name": s.Name, "elevation": s.Elevation} for s in f.by_type("IfcBuildingStorey")],
        "walls": [{"tag": w.Tag, "storey": storey_of(w), "openings": len(w.HasOpenings), "psets": psets(w)}
                  for w in f.by_type("IfcWall")],
        "openings": [{"fillings": [r.RelatedBuildingElement.is_a() for r in o.HasFillings]}
                     for o in f.by_type("IfcOpeningElement")],
        "windows": len(f.by_type("IfcWindow")),
        "doors": len(f.by_type("IfcDoor")),
        "spaces": [{"name": s.Name, "storey": storey_of(s), "psets": psets(s)} for s in f.by_type("IfcSpace")],
    }))


if __name__ == "__main__":
    {"read": read, "write": write, "ifc": ifc}[sys.argv[1]](sys.argv[2])
