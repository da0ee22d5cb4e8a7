#!/usr/bin/env python3
# Largest jump between consecutive poses of an estimated TUM trajectory that the ground truth
# does not have: |R_est_k^T (p_est_k+1 - p_est_k) - R_gt_k^T (p_gt_k+1 - p_gt_k)|, frame-free.
# Usage: max_jump.py EST.tum GT.tum   (GT at a higher rate; interpolated at the estimate stamps)
import sys, bisect
def load(p): return [list(map(float,l.split())) for l in open(p) if l.strip() and not l.startswith('#')]
def R(q):
    x,y,z,w=q; return [[1-2*(y*y+z*z),2*(x*y-z*w),2*(x*z+y*w)],[2*(x*y+z*w),1-2*(x*x+z*z),2*(y*z-x*w)],[2*(x*z-y*w),2*(y*z+x*w),1-2*(x*x+y*y)]]
def RTv(M,v): return [sum(M[r][c]*v[r] for r in range(3)) for c in range(3)]
est=load(sys.argv[1]); gt=load(sys.argv[2]); gts=[g[0] for g in gt]
def interp(t):
    i=bisect.bisect_left(gts,t); i=min(max(i,1),len(gt)-1); a,b=gt[i-1],gt[i]
    f=(t-a[0])/(b[0]-a[0]) if b[0]>a[0] else 0
    return [a[1+j]*(1-f)+b[1+j]*f for j in range(3)], R(a[4:8] if f<0.5 else b[4:8])
best=0;bt=0
for k in range(len(est)-1):
    t0,t1=est[k][0],est[k+1][0]
    if t0<gts[0] or t1>gts[-1]: continue
    de=RTv(R(est[k][4:8]),[est[k+1][1+j]-est[k][1+j] for j in range(3)])
    pg0,Rg0=interp(t0); pg1,_=interp(t1)
    dg=RTv(Rg0,[pg1[j]-pg0[j] for j in range(3)])
    jmp=sum((de[j]-dg[j])**2 for j in range(3))**0.5
    if jmp>best: best,bt=jmp,t0-est[0][0]
print("max jump %.1f mm at %.1f s"%(1e3*best,bt))
