"""Writes an OBJ of COPIES x the source's faces (default 10 x the 100k-face smithsonian scan =
1M faces) for the loading bench: the source's lines repeated, each copy's positions shifted
along x by its extent so that no two copies share a vertex, its indices offset, its mtllib,
usemtl and texture kept (the MTL and texture are linked beside the output).

    python3 bench/speed/make_big_obj.py SOURCE.obj OUT.obj [COPIES=10]
"""

import os
import sys


def link_beside(source: str, out: str) -> None:
    """Links every file beside SOURCE but the OBJs (its MTL, textures, SOURCE.md) beside OUT."""
    src_dir, out_dir = os.path.dirname(os.path.abspath(source)), os.path.dirname(os.path.abspath(out))
    for name in os.listdir(src_dir):
        if not name.endswith(".obj") and os.path.isfile(os.path.join(src_dir, name)):
            link = os.path.join(out_dir, name)
            if not os.path.exists(link):
                os.symlink(os.path.join(src_dir, name), link)


def main() -> None:
    source, out = sys.argv[1], sys.argv[2]
    copies = int(sys.argv[3]) if len(sys.argv) > 3 else 10
    with open(source) as f:
        lines = f.read().splitlines()
    counts = {"v": 0, "vt": 0, "vn": 0}
    xs = []
    for line in lines:
        kind = line.split(" ", 1)[0]
        if kind in counts:
            counts[kind] += 1
            if kind == "v":
                xs.append(float(line.split()[1]))
    width = (max(xs) - min(xs)) * 1.1
    header = [line for line in lines if line.startswith("mtllib")]
    body = [line for line in lines if not line.startswith("mtllib")]
    with open(out, "w") as f:
        f.write("\n".join(header) + "\n")
        for k in range(copies):
            for line in body:
                kind, _, rest = line.partition(" ")
                if kind == "v":
                    x, y, z, *more = rest.split()
                    f.write(" ".join(["v", repr(float(x) + k * width), y, z, *more]) + "\n")
                elif kind == "f":
                    corners = []
                    for corner in rest.split():
                        parts = corner.split("/")
                        offsets = [counts["v"], counts["vt"], counts["vn"]]
                        corners.append("/".join(str(int(p) + k * o) if p else "" for p, o in zip(parts, offsets)))
                    f.write("f " + " ".join(corners) + "\n")
                else:
                    f.write(line + "\n")
    link_beside(source, out)


if __name__ == "__main__":
    main()
