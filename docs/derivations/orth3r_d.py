import numpy as np, itertools
from scipy.optimize import brentq, minimize
from orth3r import fk, Jeq15, P
from orth3r_c import ikv, analyse
np.set_printoptions(precision=10, suppress=True)
def best_combo(g):
    S=[ikv(p,g,N=2000) for p in P]
    if any(len(s)==0 for s in S): return None
    best=None
    for c in itertools.product(*[range(len(s)) for s in S]):
        sc=sum(np.cos(S[i][j][1]) for i,j in enumerate(c))
        if best is None or abs(sc)<abs(best[0]): best=(sc,[S[i][j] for i,j in enumerate(c)])
    return best
def obj(g):
    if np.any(g<0.05): return 10+np.sum(np.minimum(g,0)**2)
    b=best_combo(g)
    return 10.0 if b is None else abs(b[0])
def tracked_S(g,ref):
    """sum cos th2 with postures continued from reference thetas"""
    tot=0
    for p,th0 in zip(P,ref):
        sols=ikv(p,g,N=2000)
        if not sols: return np.nan
        k=np.argmin([np.linalg.norm(np.angle(np.exp(1j*(s-th0)))) for s in sols]); tot+=np.cos(sols[k][1])
    return tot
rng=np.random.default_rng(7)
starts=[np.array([2.5,1.75,3.25,2.5]),np.array([1.75,2.5,2.5,3.25])]+[rng.uniform([1,1,2,1.5],[3,3,4,4]) for _ in range(6)]
found=[]
for g0 in starts:
    r=minimize(obj,g0,method='Nelder-Mead',options={'xatol':1e-10,'fatol':1e-12,'maxiter':1500})
    g=r.x.copy(); b=best_combo(g)
    if b is None or abs(b[0])>1e-2: print("start",np.round(g0,4),"-> no S=0 design (obj %.3g)"%r.fun); continue
    ref=b[1]
    # 1-D polish along d4 using continuation of postures
    f=lambda t: tracked_S(np.r_[g[:3],t],ref)
    h=1e-4; lo,hi=g[3]-h,g[3]+h
    while np.sign(f(lo))==np.sign(f(hi)) and h<0.1: h*=2; lo,hi=g[3]-h,g[3]+h
    if np.sign(f(lo))!=np.sign(f(hi)): g[3]=brentq(f,lo,hi,xtol=1e-15)
    b=best_combo(g)
    J=np.vstack([Jeq15(t) for t in b[1]]); ri=np.linalg.svd(J,compute_uv=False)[0]
    res=max(np.linalg.norm(fk(t,g)-p) for t,p in zip(b[1],P))
    print("start %s -> design (d2,r2,d3,d4)=%s  sum cos th2=%.3e  RI2=%.15f  RI2-sqrt5=%.2e  max FK res=%.1e"%(np.round(g0,4),np.round(g,10),b[0],ri,ri-np.sqrt(5),res))
    print("      postures th(deg):",[list(np.round(np.degrees(t),4)) for t in b[1]])
    print("      per-pose sigma_max:",np.round([np.sqrt(1+abs(np.cos(t[1]))) for t in b[1]],8)," smallest semi-axis at P%d"%(1+np.argmax([abs(np.cos(t[1])) for t in b[1]])))
    found.append(g)
