"""Padded neighbour slots of lane groups on the main job's graphs (dev/wip/README.md).

Strongly connected G(n, 0.3) digraphs as sweeps/default.toml draws them; for groups of 8
runs, the slots the lanes compute (sum over agents of the group's largest in-degree, times
8) over the useful ones (the sum of in-degrees), grouped in run order and by a greedy best
fit. `python3 dev/wip/padding_estimate.py NR` with NR runs of one size to choose from (24:
one record batch of the main job; 376: two batches' worth).
"""
import random
random.seed(1)
def er(n,p=0.3):
    while True:
        A=[[j for j in range(n) if j!=i and random.random()<p] for i in range(n)]
        # strongly connected check
        def reach(adj):
            seen={0};st=[0]
            while st:
                u=st.pop()
                for v in adj[u]:
                    if v not in seen: seen.add(v);st.append(v)
            return len(seen)==n
        out=[[] for _ in range(n)]
        for i in range(n):
            for j in A[i]: out[j].append(i)
        if reach(A) and reach(out): return [len(a) for a in A]
import sys
NR=int(sys.argv[1]) if len(sys.argv)>1 else 24
for n in [5,7,10,15]:
    runs=[er(n) for _ in range(NR)]
    useful=sum(sum(r) for r in runs)
    def cost(groups): return sum(8*sum(max(r[i] for r in g) for i in range(n)) for g in groups)
    seq=[runs[k:k+8] for k in range(0,len(runs),8)]
    # greedy best fit
    rem=list(runs); groups=[]
    rem.sort(key=lambda r:-sum(r))
    while rem:
        g=[rem.pop(0)]
        while len(g)<8 and rem:
            mx=[max(r[i] for r in g) for i in range(n)]
            best=min(range(len(rem)),key=lambda k:sum(max(0,rem[k][i]-mx[i]) for i in range(n)))
            g.append(rem.pop(best))
        groups.append(g)
    print(n, "in order %.2f"%(cost(seq)/useful), "best-fit %.2f"%(cost(groups)/useful))
