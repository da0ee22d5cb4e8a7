# Median table over several rounds of compare.sh:
#   python3 bench/peers/aggregate.py [--extra-walkway FASTLIO_RUN_DIR] ROUND1/rows.jsonl ROUND2/rows.jsonl ...
# --extra-walkway: an extra `fastlio2.sh run` output folder of the walkway scene, whose FAST-LIO2
# timings join the walkway row.
import json, statistics, sys
args = sys.argv[1:]
extra_dir = None
if args[:1] == ["--extra-walkway"]:
    extra_dir, args = args[1], args[2:]
rounds = [[json.loads(l) for l in open(p) if l.strip()] for p in args]
scenes = [r["scene"] for r in rounds[0]]
extra = {}  # the earlier FAST-LIO2 walkway run
if extra_dir:
    for s in ("default", "fine"):
        extra[s] = json.load(open("%s/%s/summary.json" % (extra_dir, s)))
def vals(scene, key):
    v = [r[key] for rs in rounds for r in rs if r["scene"] == scene and r.get(key) is not None]
    return v
f = lambda x, d=1: "n/a" if x is None else "%.*f" % (d, x)
def cell(v, d=1):
    if not v: return "n/a"
    m = statistics.median(v)
    return f(m, d) + (" (" + ", ".join(f(x, d) for x in v) + ")" if len(v) > 1 else "")
print("| scene | crackscan ATE [mm] | crackscan ms/scan, wall (2 TBB threads) | crackscan CPU ms/scan | FAST-LIO2 ATE [mm], defaults (filter 4, 0.5 m) | FAST-LIO2 ATE [mm], filter 2, 0.2 m | FAST-LIO2 ms/scan, defaults | FAST-LIO2 ms/scan, fine |")
print("|---|---|---|---|---|---|---|---|")
for sc in scenes:
    fd = vals(sc, "fastlio2_default_ms_median"); ff = vals(sc, "fastlio2_fine_ms_median")
    if sc == "walkway" and extra:
        fd = [extra["default"]["ms_per_scan_median"]] + fd; ff = [extra["fine"]["ms_per_scan_median"]] + ff
    def ate(key):
        v = vals(sc, key)
        s = f(v[0], 2)
        if len(v) > 1 and max(v) - min(v) > 0.005: s = " / ".join(f(x, 2) for x in v)
        return s
    print("| %s | %s | %s | %s | %s | %s | %s | %s |" % (sc, ate("crackscan_ate_mm"), cell(vals(sc, "crackscan_ms_wall_median")),
          cell(vals(sc, "crackscan_ms_cpu_median")), ate("fastlio2_default_ate_mm"), ate("fastlio2_fine_ate_mm"), cell(fd), cell(ff)))
