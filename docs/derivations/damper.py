import numpy as np
from scipy.optimize import minimize_scalar
np.set_printoptions(precision=10)
F0, w, X0 = 10.0, 2*np.pi, 0.1
Mmax = F0/(w**2*X0)
def Cd_of(alpha): return F0/(w*X0)*np.sqrt(1-alpha**2)
def model(F0_, w_, M, Cd):
    X = F0_/(w_*np.sqrt(Cd**2+w_**2*M**2)); phi = np.arctan(w_*M/Cd); return X, phi
def Jpaper(a): return np.array([[1.0, -1-a**2],[0.0, a*np.sqrt(1-a**2)]])
print("M_max = %.10f kg" % Mmax)
print("Cd(alpha=0) = F0/(w X0) = %.10f" % Cd_of(0.0))
# (a) FD check (central diff in log F0, log w)
for a in (0.3,0.5,0.8):
    M, Cd = a*Mmax, Cd_of(a)
    X, ph = model(F0,w,M,Cd)
    assert abs(X-X0)<1e-12
    h=1e-6; J=np.zeros((2,2))
    for j in range(2):
        pp_=(F0*np.exp(h),w) if j==0 else (F0,w*np.exp(h))
        pm_=(F0*np.exp(-h),w) if j==0 else (F0,w*np.exp(-h))
        Xp,pp=model(*pp_,M,Cd); Xm,pm=model(*pm_,M,Cd)
        J[0,j]=(np.log(Xp)-np.log(Xm))/(2*h); J[1,j]=(pp-pm)/(2*h)
    print("alpha=%.1f FD J=\n%s\n paper J=\n%s\n max abs diff=%.2e"%(a,J,Jpaper(a),np.abs(J-Jpaper(a)).max()))
def sv(a): return np.linalg.svd(Jpaper(a),compute_uv=False)
RI1=lambda a: sv(a)[0]/sv(a)[1]
RI2=lambda a: sv(a)[0]
r=minimize_scalar(RI1,bounds=(1e-6,1-1e-9),method='bounded',options={'xatol':1e-12})
print("(b) argmin RI1 alpha=%.10f  RI1=%.10f  M=%.8f kg Cd=%.8f"%(r.x,r.fun,r.x*Mmax,Cd_of(r.x)))
# golden section cross check
from scipy.optimize import golden
g=golden(RI1,brack=(0.3,0.55,0.8),tol=1e-12); print("   golden: alpha=%.10f RI1=%.10f"%(g,RI1(g)))
# analytic: cond+1/cond = ||J||_F^2/|det|
f=lambda a: (1+(1+a**2)**2+a**2*(1-a**2))/(a*np.sqrt(1-a**2))
r2=minimize_scalar(f,bounds=(1e-6,1-1e-9),method='bounded',options={'xatol':1e-13}); print("   via ||J||_F^2/det: alpha=%.10f"%r2.x)
# (c)
A=np.linspace(1e-6,1-1e-9,200001); s=np.array([sv(a) for a in A])
print("(c) RI2 monotone increasing on grid:", np.all(np.diff(s[:,0])>0), " RI2(0+)=%.8f RI2(1-)=%.8f"%(s[0,0],s[-1,0]))
print("(d) Cd(1/2)=%.10f N s/m, M=%.10f kg"%(Cd_of(0.5),0.5*Mmax))
area=np.pi/(s[:,0]*s[:,1]); semi=1/s[:,0]
i=np.argmin(area); print("(e) min area at alpha=%.8f (1/sqrt2=%.8f) area=%.10f (=2pi=%.10f); area is inf at alpha->0 and ->1"%(A[i],1/np.sqrt(2),area[i],2*np.pi))
ra=minimize_scalar(lambda a: np.pi/abs(np.linalg.det(Jpaper(a))),bounds=(1e-6,1-1e-9),method='bounded',options={'xatol':1e-12}); print("    refined min-area alpha=%.10f"%ra.x)
print("    smallest semi-axis 1/smax: decreasing in alpha, inf-imum at alpha->1: 1/smax(1-)=%.8f (=1/sqrt(5)=%.8f)"%(semi[-1],1/np.sqrt(5)), np.all(np.diff(semi)<0))
print("    at RI1-argmin alpha=%.6f: area=%.8f, 1/smax=%.8f, semi-axes=%s"%(r.x,np.pi/np.prod(sv(r.x)),1/sv(r.x)[0],1/sv(r.x)))
for a in (0.1,0.3,0.5,0.54,0.7071,0.8,0.9,0.99):
    ss=sv(a); print("    alpha=%.4f s=(%.6f,%.6f) semi-axes=(%.6f,%.6f) area=%.6f RI1=%.6f"%(a,ss[0],ss[1],1/ss[0],1/ss[1],np.pi/ss.prod(),ss[0]/ss[1]))
# (f) worst case over box corners
corners=[np.array([p,q]) for p in (-.1,.1) for q in (-.1,.1)]
wc=lambda a: max(np.linalg.norm(Jpaper(a)@c) for c in corners)
Ag=np.linspace(0.5,1-1e-9,50001); v=np.array([wc(a) for a in Ag])
k=np.argmin(v); print("(f) worst-corner min on [0.5,1): alpha=%.8f worst=%.10f Cd=%.8f; monotone increasing: %s; worst(1-)=%.8f"%(Ag[k],v[k],Cd_of(Ag[k]),np.all(np.diff(v)>0),v[-1]))
# also worst-case over the whole box (== corners for convex norm), and per-output worst case
print("    analytic worst^2 = 0.01*((2+a^2)^2 + a^2(1-a^2)), derivative 2a(4+5a^2)*... >0")
# true nonlinear worst-case check at alpha=0.5 with M, Cd fixed
M,Cd=0.5*Mmax,Cd_of(0.5); X,ph=model(F0,w,M,Cd)
for c in corners:
    Xn,pn=model(F0*(1+c[0]),w*(1+c[1]),M,Cd); print("    nonlinear corner",c," dX/X=%.6f dphi=%.6f norm=%.6f | linear norm=%.6f"%((Xn-X)/X,pn-ph,np.hypot((Xn-X)/X,pn-ph),np.linalg.norm(Jpaper(.5)@c)))
# extra: where is the LARGEST semi-axis 1/s_min smallest (i.e. s_min max)?
rb=minimize_scalar(lambda a:-sv(a)[1],bounds=(1e-6,1-1e-9),method='bounded',options={'xatol':1e-12})
print("(e') largest semi-axis 1/smin minimal at alpha=%.10f, 1/smin=%.10f"%(rb.x,1/sv(rb.x)[1]))
print("closed forms: sqrt(2/7)=%.10f, 3+sqrt(10)=%.10f"%(np.sqrt(2/7),3+np.sqrt(10)))
