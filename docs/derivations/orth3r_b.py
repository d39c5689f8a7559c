import numpy as np, itertools
from scipy.optimize import least_squares, minimize_scalar, minimize
from orth3r import fk, fk_closed, Jeq15, ik, G0, P
np.set_printoptions(precision=8, suppress=True)
rng=np.random.default_rng(1)
# independent reachability check for P3: multistart least squares
best=1e9
for _ in range(300):
    r=least_squares(lambda t: fk_closed(t,G0)-P[2], rng.uniform(-np.pi,np.pi,3),xtol=1e-14,ftol=1e-14)
    best=min(best,np.linalg.norm(r.fun))
print("P3 multistart min ||FK-P3|| = %.8f (unreachable if >0)"%best)
# min distance from workspace: maximise horizontal radius at z=2
d2,r2,d3,d4=G0
def negR2(t3,br=1):
    rho=d3+d4*np.cos(t3); q=rho**2-4
    return 1e9 if q<0 else -((d2+br*np.sqrt(q))**2+(r2+d4*np.sin(t3))**2)
T=np.linspace(-np.pi,np.pi,200001); v=np.array([negR2(t) for t in T]); i=v.argmin()
r=minimize_scalar(negR2,bounds=(T[i-2],T[i+2]),method='bounded',options={'xatol':1e-12})
print("max horizontal radius reachable at z=2: %.8f (at th3=%.6f deg); needed sqrt(61)=%.8f"%(np.sqrt(-r.fun),np.degrees(r.x),np.sqrt(61)))
print("upper bound on |E|: sqrt((d2+d3)^2+r2^2)+d4 = %.8f ; |P3|=%.8f"%(np.hypot(d2+d3,r2)+d4,np.linalg.norm(P[2])))
# check permutations of the four values (possible mislabelling)
vals=[1.75,2.5,3.25,2.5]
print("permutations of (1.75,2.5,3.25,2.5) as (d2,r2,d3,d4) reaching all 5 points:")
for perm in sorted(set(itertools.permutations(vals))):
    n=[len(ik(p,np.array(perm),N=20000)) for p in P]
    print("   ",perm,"solutions per point:",n)
