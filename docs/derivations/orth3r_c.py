import numpy as np, itertools
from scipy.optimize import brentq, least_squares, minimize
from orth3r import fk, Jeq15, P
np.set_printoptions(precision=8, suppress=True)
def ikv(p,g,N=4000):
    """all IK solutions; vectorised theta3 scan on both branches + brentq + LSQ polish"""
    d2,r2,d3,d4=g; x,y,z=p; out=[]
    T=np.linspace(-np.pi,np.pi,N+1)
    for br in (1,-1):
        def F(t3):
            rho=d3+d4*np.cos(t3); q=rho**2-z**2
            return np.where(q>=0,(d2+br*np.sqrt(np.abs(q)))**2+(r2+d4*np.sin(t3))**2-(x*x+y*y),np.nan)
        V=F(T)
        idx=np.where(np.isfinite(V[:-1])&np.isfinite(V[1:])&(V[:-1]*V[1:]<0))[0]
        for i in idx:
            t3=brentq(lambda t: float(F(t)),T[i],T[i+1],xtol=1e-15)
            rho=d3+d4*np.cos(t3); rc2=br*np.sqrt(rho**2-z**2)
            t2=np.arctan2(-z/rho,rc2/rho)
            a=d2+rc2; b=r2+d4*np.sin(t3); t1=np.arctan2(y,x)-np.arctan2(b,a)
            th=np.array([t1,t2,t3])
            th=least_squares(lambda t: fk(t,g)-p, th, xtol=1e-15,ftol=1e-15,gtol=1e-15).x
            th=(th+np.pi)%(2*np.pi)-np.pi
            if np.linalg.norm(fk(th,g)-p)<1e-9 and not any(np.linalg.norm(np.angle(np.exp(1j*(th-o))))<1e-7 for o in out): out.append(th)
    return out
def analyse(g,label,pts=P,verbose=True):
    S=[ikv(p,g) for p in pts]
    if verbose:
        print("== design %s (d2,r2,d3,d4)=%s: solutions per point %s"%(label,np.round(g,10),[len(s) for s in S]))
    reach=[i for i,s in enumerate(S) if len(s)>0]
    combos=list(itertools.product(*[range(len(S[i])) for i in reach]))
    res=[]
    for c in combos:
        J=np.vstack([Jeq15(S[i][j]) for i,j in zip(reach,c)])
        sc=sum(np.cos(S[i][j][1]) for i,j in zip(reach,c))
        ri=np.linalg.svd(J,compute_uv=False)[0]; assert abs(ri-np.sqrt(len(reach)+abs(sc)))<1e-10
        # smallest semi-axis point
        sm=[np.linalg.svd(Jeq15(S[i][j]),compute_uv=False)[0] for i,j in zip(reach,c)]
        res.append((ri,sc,c,reach[int(np.argmax(sm))]+1))
    res.sort(key=lambda t:t[0])
    if verbose:
        print("   stacked %dx3 over points %s: %d posture combos; RI2 min=%.10f (sum cos th2=%.3e, combo %s)  max=%.10f (sum=%.6f); lower bound sqrt(%d)=%.10f"%(3*len(reach),[i+1 for i in reach],len(res),res[0][0],res[0][1],res[0][2],res[-1][0],res[-1][1],len(reach),np.sqrt(len(reach))))
        for ri,sc,c,pm in res: print("     combo %s: RI2=%.10f sum cos=% .6f  smallest-semi-axis ellipsoid at P%d"%(c,ri,sc,pm))
    return S,res
if __name__=="__main__":
    G0=np.array([1.75,2.5,3.25,2.5])
    S,res=analyse(G0,"paper")
    for k,s in enumerate(S):
        for th in s: print("   P%d th=%s deg cos th2=% .8f sigma_max(J_i)=sqrt(1+|c2|)=%.8f semi-axis=%.8f"%(k+1,np.round(np.degrees(th),6),np.cos(th[1]),np.sqrt(1+abs(np.cos(th[1]))),1/np.sqrt(1+abs(np.cos(th[1])))))
    analyse(np.array([1.75,2.5,2.5,3.25]),"swap d3<->d4")
    analyse(np.array([2.5,1.75,3.25,2.5]),"swap d2<->r2")
