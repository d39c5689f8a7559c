import numpy as np, itertools
from scipy.optimize import minimize_scalar, brentq
P=np.array([[1,5],[2,7],[3,7],[4,6]],float); n=len(P)
d=np.hypot(P[:,0],P[:,1]); print("distances:",d)
r,R=d.min(),d.max(); rho=np.sqrt(np.mean(d**2))
print("(a) r=%.10f (sqrt26)  R=%.10f (sqrt58)"%(r,R))
print("(b) C_rob radius=%.10f (sqrt(189/4))"%rho)
def ik(l1,l2,p,elbow):
    c2=(p@p-l1**2-l2**2)/(2*l1*l2)
    if abs(c2)>1+1e-12: return None
    c2=np.clip(c2,-1,1); t2=elbow*np.arccos(c2)
    t1=np.arctan2(p[1],p[0])-np.arctan2(l2*np.sin(t2),l1+l2*np.cos(t2))
    return t1,t2
def fk(l1,l2,t1,t2): return np.array([l1*np.cos(t1)+l2*np.cos(t1+t2),l1*np.sin(t1)+l2*np.sin(t1+t2)])
def Jx(t1,t2): return np.array([[np.cos(t1),np.cos(t1+t2)],[np.sin(t1),np.sin(t1+t2)]])
def Jk(l1,l2,t1,t2): return np.array([[-l1*np.sin(t1)-l2*np.sin(t1+t2),-l2*np.sin(t1+t2)],[l1*np.cos(t1)+l2*np.cos(t1+t2),l2*np.cos(t1+t2)]])
l1o=np.sqrt(rho**2/1.5); l2o=l1o*np.sqrt(2)/2
print("D_opt exact: l1=%.10f l2=%.10f"%(l1o,l2o))
for (l1,l2) in [(5.61,3.97),(l1o,l2o)]:
    ri=[]
    for el in itertools.product((1,-1),repeat=n):
        J=[];S=0
        for p,e in zip(P,el):
            t1,t2=ik(l1,l2,p,e); assert np.allclose(fk(l1,l2,t1,t2),p,atol=1e-12)
            J.append(Jx(t1,t2)); S+=np.cos(t2)
        ri.append(np.linalg.svd(np.vstack(J),compute_uv=False)[0])
    print("(c) l1=%.6f l2=%.6f: RI2 over all 16 elbow combos min=%.12f max=%.12f ; eq11 sqrt(n+|sum c2|)=%.12f ; sum c2=%.3e"%(l1,l2,min(ri),max(ri),np.sqrt(n+abs(S)),S))
# (d) feasible arc
phi=np.linspace(0,np.pi/2,2000001); L1=rho*np.cos(phi); L2=rho*np.sin(phi)
feas=(np.abs(L1-L2)<=r)&(L1+L2>=R)
print("(d) feasible arc grid: l1 in [%.8f, %.8f]"%(L1[feas].min(),L1[feas].max()))
# exact: |l1-l2|=r on circle: l1-l2=±r, l1^2+l2^2=rho^2 -> l1 = (±r + sqrt(2rho^2 - r^2))/2
s=np.sqrt(2*rho**2-r**2); lo=(s-r)/2; hi=(s+r)/2
print("    exact: l1 in [%.10f, %.10f], l2 correspondingly [%.10f, %.10f]; phi in [%.6f, %.6f] deg"%(lo,hi,hi,lo,np.degrees(np.arctan2(hi,lo)),np.degrees(np.arctan2(lo,hi))))
print("    l1+l2 on arc min = %.8f >= R=%.8f ; the l1+l2>=R constraint alone allows l1 in [%.8f, %.8f]"%(s,R,(R-np.sqrt(2*rho**2-R**2))/2,(R+np.sqrt(2*rho**2-R**2))/2))
print("    D_opt l1=%.6f inside arc: %s"%(l1o, lo<=l1o<=hi))
# (e)
def conds(l1,l2):
    out=[]
    for p in P:
        t1,t2=ik(l1,l2,p,1); sv=np.linalg.svd(Jk(l1,l2,t1,t2),compute_uv=False); out.append(sv[0]/sv[1])
        t1b,t2b=ik(l1,l2,p,-1); svb=np.linalg.svd(Jk(l1,l2,t1b,t2b),compute_uv=False); assert abs(svb[0]/svb[1]-out[-1])<=1e-7*out[-1]
    return np.array(out)
def t2s(l1,l2): return np.degrees([np.arccos(np.clip((p@p-l1**2-l2**2)/(2*l1*l2),-1,1)) for p in P])
c=conds(l1o,l2o); print("(e) D_opt: |theta2_i| deg =",np.round(t2s(l1o,l2o),6)," cond(Jk)_i =",np.round(c,8)," max=%.8f mean=%.8f"%(c.max(),c.mean()))
c=conds(5.61,3.97); print("    (5.61,3.97): cond =",np.round(c,8))
def onarc(l1): return l1,np.sqrt(rho**2-l1**2)
for name,fn in [("max",np.max),("mean",np.mean)]:
    g=np.linspace(lo+1e-9,hi-1e-9,20001); v=[fn(conds(*onarc(x))) for x in g]; k=int(np.argmin(v))
    rr=minimize_scalar(lambda x: fn(conds(*onarc(x))),bounds=(g[max(k-2,0)],g[min(k+2,len(g)-1)]),method='bounded',options={'xatol':1e-12})
    l1s,l2s=onarc(rr.x)
    print("    minimise %s cond over arc: l1=%.8f l2=%.8f l2/l1=%.8f value=%.8f (at D_opt: %.8f); conds=%s theta2=%s"%(name,l1s,l2s,l2s/l1s,rr.fun,fn(conds(l1o,l2o)),np.round(conds(l1s,l2s),6),np.round(t2s(l1s,l2s),4)))
    # report endpoints
print("    arc endpoints: max cond at lo=%.6f hi=%.6f"%(conds(*onarc(lo+1e-9)).max(),conds(*onarc(hi-1e-9)).max()))
# claim check: for fixed theta2, minimise cond over ratio k=l2/l1
print("(e-claim) for fixed theta2: argmin_k cond(Jk(l1=1,l2=k,theta2))")
for t2d in (20,45,60,90,120,135,150,170):
    t2=np.radians(t2d)
    f=lambda k: (lambda s:s[0]/s[1])(np.linalg.svd(Jk(1,k,0.3,t2),compute_uv=False))
    rr=minimize_scalar(f,bounds=(1e-4,10),method='bounded',options={'xatol':1e-12})
    print("   theta2=%3d deg: k*=%.10f (sqrt2/2=%.10f) cond_min=%.8f"%(t2d,rr.x,np.sqrt(2)/2,rr.fun))
