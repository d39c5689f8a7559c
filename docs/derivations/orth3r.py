import numpy as np, itertools
from scipy.optimize import brentq, least_squares, minimize
np.set_printoptions(precision=8, suppress=True)
def Rx(a): c,s=np.cos(a),np.sin(a); return np.array([[1,0,0,0],[0,c,-s,0],[0,s,c,0],[0,0,0,1.]])
def Rz(a): c,s=np.cos(a),np.sin(a); return np.array([[c,-s,0,0],[s,c,0,0],[0,0,1,0],[0,0,0,1.]])
def Tx(a): T=np.eye(4); T[0,3]=a; return T
def Tz(a): T=np.eye(4); T[2,3]=a; return T
def mdh(al,d,th,r): return Rx(al)@Tx(d)@Rz(th)@Tz(r)
def fk(th,g):
    d2,r2,d3,d4=g
    T=mdh(0,0,th[0],0)@mdh(-np.pi/2,d2,th[1],r2)@mdh(np.pi/2,d3,th[2],0)
    return (T@np.array([d4,0,0,1.]))[:3]
def fk_closed(th,g):
    d2,r2,d3,d4=g; t1,t2,t3=th; rho=d3+d4*np.cos(t3); b=r2+d4*np.sin(t3); a=d2+rho*np.cos(t2)
    return np.array([np.cos(t1)*a-np.sin(t1)*b, np.sin(t1)*a+np.cos(t1)*b, -rho*np.sin(t2)])
def Jeq15(th):
    c1,s1,c2,s2=np.cos(th[0]),np.sin(th[0]),np.cos(th[1]),np.sin(th[1])
    return np.array([[c1,-s1,c1*c2],[s1,c1,s1*c2],[0,0,-s2]])
G0=np.array([1.75,2.5,3.25,2.5])
# (a)
rng=np.random.default_rng(0); mx=0; mc=0
for _ in range(20):
    th=rng.uniform(-np.pi,np.pi,3); h=1e-6; J=np.zeros((3,3))
    for j in range(3):
        e=np.zeros(4); e[j]=h; J[:,j]=(fk(th,G0+e)-fk(th,G0-e))/(2*h)
    mx=max(mx,np.abs(J-Jeq15(th)).max()); mc=max(mc,np.abs(fk(th,G0)-fk_closed(th,G0)).max())
print("(a) FK closed form: x=c1(d2+rho c2)-s1(r2+d4 s3), y=s1(d2+rho c2)+c1(r2+d4 s3), z=-rho s2, rho=d3+d4 c3")
print("    max |FK_matrix - FK_closed| = %.2e ; max |FD dE/d[d2,r2,d3] - eq15| over 20 random poses = %.2e"%(mc,mx))
P=np.array([[1,1,1],[2,-2,3],[5,6,2],[-1,-4,3],[2,3,5]],float)
def ik(p,g,N=200000):
    d2,r2,d3,d4=g; x,y,z=p; sols=[]
    for br in (1,-1):
        def F(t3):
            rho=d3+d4*np.cos(t3); q=rho**2-z**2
            if q<0: return np.nan
            a=d2+br*np.sqrt(q); b=r2+d4*np.sin(t3)
            return a*a+b*b-(x*x+y*y)
        T=np.linspace(-np.pi,np.pi,N+1); V=np.array([F(t) for t in T])
        for i in range(N):
            if np.isfinite(V[i]) and np.isfinite(V[i+1]) and V[i]*V[i+1]<0:
                t3=brentq(F,T[i],T[i+1],xtol=1e-15)
                rho=d3+d4*np.cos(t3); c2r=br*np.sqrt(rho**2-z**2)   # rho*c2
                t2=np.arctan2(-z,c2r) if rho>0 else np.arctan2(z,-c2r)
                a=d2+rho*np.cos(t2); b=r2+d4*np.sin(t3)
                t1=np.arctan2(y,x)-np.arctan2(b,a)
                th=np.array([t1,t2,t3]); th=(th+np.pi)%(2*np.pi)-np.pi
                # polish
                res=least_squares(lambda t: fk(t,g)-p, th, xtol=1e-15,ftol=1e-15,gtol=1e-15)
                th=(res.x+np.pi)%(2*np.pi)-np.pi
                sols.append(th)
            elif V[i]==0: print("exact zero at grid",T[i])
    # dedupe
    out=[]
    for s in sols:
        if not any(np.linalg.norm(np.angle(np.exp(1j*(s-o))))<1e-7 for o in out): out.append(s)
    return out
if __name__=="__main__":
    # sanity on rho sign for this design: rho=d3+d4 c3 >= 0.75>0
    allsols=[]
    for k,p in enumerate(P):
        S=ik(p,G0); allsols.append(S)
        print("(b) P%d %s: %d IK solutions"%(k+1,p,len(S)))
        for s in S:
            J=Jeq15(s); sv=np.linalg.svd(J,compute_uv=False)
            print("     th(deg)=%s  FKres=%.1e  cos th2=% .8f  sigma_max(J_i)=%.8f  1/sigma_max=%.8f"%(np.round(np.degrees(s),6),np.linalg.norm(fk(s,G0)-p),np.cos(s[1]),sv[0],1/sv[0]))
    # (c) -> see orth3r_c.py (P3 unreachable, handled there)
    raise SystemExit
    combos=list(itertools.product(*[range(len(S)) for S in allsols]))
    vals=[]
    for c in combos:
        J=np.vstack([Jeq15(allsols[i][j]) for i,j in enumerate(c)])
        sumc=sum(np.cos(allsols[i][j][1]) for i,j in enumerate(c))
        ri=np.linalg.svd(J,compute_uv=False)[0]; vals.append((ri,sumc,c))
        assert abs(ri-np.sqrt(5+abs(sumc)))<1e-10
    vals.sort()
    print("(c) %d posture combinations; RI2 min=%.10f (combo %s, sum cos th2=%.6f) max=%.10f (combo %s, sum cos=%.6f); sqrt5=%.10f"%(len(vals),vals[0][0],vals[0][2],vals[0][1],vals[-1][0],vals[-1][2],vals[-1][1],np.sqrt(5)))
    print("    RI2 = sqrt(5+|sum_i cos th2_i|) verified for all combos")
    print("    smallest few:",[(round(v[0],8),v[2]) for v in vals[:6]])
    np.save("sols.npy",np.array([np.array(S) for S in allsols],dtype=object),allow_pickle=True)
