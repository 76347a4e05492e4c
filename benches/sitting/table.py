#!/usr/bin/env python3
"""Summarises the output of benches/sitting/run.sh as the Markdown table of BENCHMARKS.md: per mesh,
thread count and accelerator the best of the rounds (build: the smallest), and each round's ratio to
Embree of the same round (the range over rounds; with --median, absolute figures are medians and ratios
"median [min, max]"). Usage:
table.py [--median] OUTPUT"""
import json,re,sys,collections,statistics
MEDIAN="--median" in sys.argv[1:]
sys.argv=[a for a in sys.argv if a!="--median"]
rows=collections.defaultdict(list)   # (mesh,T,accel) -> list of dict per round
meshes=[]                            # in the order the output names them
emb={}
emb_robust={}
cur=None
for line in open(sys.argv[1]):
    m=re.match(r"### round (\d+) mesh (\w+) T (\d+)",line)
    if m:
        cur=(int(m.group(1)),m.group(2),int(m.group(3)))
        if cur[1] not in meshes: meshes.append(cur[1])
        continue
    if line.startswith("RESULT") or line.startswith("ROBUST"):
        kv=dict(x.split("=") for x in line.split()[1:])
        e={"primary":float(kv["primary_mrays"]),"shadow":float(kv["shadow_mrays"]),"incoherent":float(kv["incoherent_mrays"]),"build":float(kv["build_ms"])}
        name="Embree" if line.startswith("RESULT") else "Embree robust"
        (emb if name=="Embree" else emb_robust)[cur]=e
        rows[(cur[1],cur[2],name)].append((cur[0],e))
        continue
    if line.startswith("JSON "):
        j=json.loads(line[5:])
        name=j["accel"]+("" if j["accel"]!="bvh-wide" else " "+j["layout"])
        if j.get("intersector","watertight")!="watertight": name+=" "+j["intersector"]
        opt=j.get("leaf_cluster_option","auto")
        if opt=="1": name+=" no-clusters"
        elif opt!="auto": name+=" cluster"+opt
        key=(cur[1],cur[2],name)
        lst=rows[key]
        if not lst or lst[-1][0]!=cur[0]: lst.append((cur[0],{"build":j["build_ms"]}))
        lst[-1][1][j["rays"]]=j["mrays_per_s"]
print("| mesh | T | accel | primary | shadow | incoherent | build ms | primary ×Embree | shadow ×Embree | incoh. ×Embree | build ×Embree |")
print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
order=["Embree","Embree robust","bvh","bvh-obvhs","bvh-wide avx8","bvh-wide avx8 moller","bvh-wide avx8 no-clusters","bvh-wide avx8 cluster16","bvh-wide sse4"]
KEYS=["primary","shadow","incoherent","build"]
def ratio(rs,ref,mesh,T,k):
    v=[]
    for rnd,r in rs:
        e=ref.get((rnd,mesh,T))
        if e: v.append(r[k]/e[k])
    if not v: return ""
    lo,hi=min(v),max(v)
    if MEDIAN: return "%.2f [%.2f, %.2f]"%(statistics.median(v),lo,hi)
    return ("%.2f"%lo) if abs(hi-lo)<0.005 else "%.2f–%.2f"%(lo,hi)
for mesh in meshes:
    for T in [1,2]:
        for a in order:
            rs=rows.get((mesh,T,a))
            if not rs: continue
            def fmt(k):
                v=[r[k] for _,r in rs]
                if MEDIAN: return ("%.2f" if k!="build" else "%.0f")%statistics.median(v)
                return "%.2f"%max(v) if k!="build" else "%.0f"%min(v)
            cells=[fmt(k) for k in KEYS]
            rat=[ratio(rs,emb,mesh,T,k) for k in KEYS] if a!="Embree" else ["1"]*4
            label = "**%s**"%a if a=="bvh-wide avx8" else a
            print("| %s | %d | %s | %s | %s |"%("knot1m" if mesh=="knot" else mesh,T,label," | ".join(cells)," | ".join(rat)))
if emb_robust:
    print()
    print("| mesh | T | ours (bvh-wide avx8) against | primary | shadow | incoherent | build |")
    print("|---|---|---|---:|---:|---:|---:|")
    for mesh in meshes:
        for T in [1,2]:
            for a,ref,refname in [("bvh-wide avx8",emb_robust,"watertight × Embree robust (Pluecker)"),("bvh-wide avx8 moller",emb,"Möller × Embree default (Möller)")]:
                rs=rows.get((mesh,T,a))
                if not rs: continue
                print("| %s | %d | %s | %s |"%("knot1m" if mesh=="knot" else mesh,T,refname," | ".join(ratio(rs,ref,mesh,T,k) for k in KEYS)))
