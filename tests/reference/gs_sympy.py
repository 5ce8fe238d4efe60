# Independent transcription of the supplement's GS theory (sympy + mpmath), written apart from
# core/gs.c: it prints the reference table of tests/test_gs_reference.c. Run: python3 tests/reference/gs_sympy.py
# (needs python3-sympy; not part of make test).
import sympy as sp, mpmath as mp, sys
al,be,k,th,a20,a02,a11,a00,eps=sp.symbols('alpha beta kappa theta a20 a02 a11 a00 eps')
at=(1+al)/2; bt=k/(1+k)*(1+be)/2
b=(2*a11-a00)
mu20=4*(at*(1-at)+bt*(1-bt))*(1+3*a20/16)-4*bt**2*th/k*(1-a20/16+b/8)
mu02=4*bt/k*((1-bt/k)*(1-a20/16+b/8)-bt/th*(1+3*a20/16))
mu40=(16*(at**3*(2-at)+bt**3*(2-bt)-at*bt*(1-at-bt+at*bt))+22*(at+bt)-38*(at**2+bt**2)
 -15*(at*bt*(sp.Rational(23,15)-at-bt+at*bt)-sp.Rational(269,120)*(at+bt)+sp.Rational(357,120)*(at**2+bt**2)-at**3*(2-at)-bt**3*(2-bt))*a20
 -22*bt**2*th/k*(1+41*a20/176+3*b/8)+16*bt**2*th/k*(at*(1-at)+2*bt*(1-bt))*(1+3*a20/16+3*b/8)
 -16*bt**4*th**2/k**2*(1-a20/16+a02/2+b/4))
mu22=(6*(at*(1-at)+bt*(1-bt)-4*at*bt/(3*k)*(1-at)*(1-bt/k)-8*bt**2/(3*k)*(sp.Rational(3,4)-bt-bt/k+2*bt**2/k))*(1+3*a20/16+3*b/8)
 +7*bt/k*(1-bt/k)*(1+29*a20/112)-3*bt**2/(2*k*th)*a20
 -8*bt**2/(k*th)*(sp.Rational(9,8)-at*(1-at)-2*bt*(1-bt))*(1+15*a20/16)
 -bt**2*th/k*(5-8*bt/k*(1-bt/k))*a02-8*bt**2*th/k*(1-2*bt/k*(1-bt/k))*(1-a20/16+b/4)
 +3*(bt/k*(sp.Rational(37,12)-2*bt-7*bt/(4*k))+at+bt-4*at*bt/(3*k))*b/2
 +(5*(at+bt)-3*(at**2+bt**2)+4*bt/k*(1-bt)-bt**2/k**2*(2+k*th))*3*a00/4)
mu04=bt/k*(4*(1-bt/k)*(5-4*bt/k*(1-bt/k))*(1-a20/16)-4*bt/th*(5-8*bt/k*(1-bt/k))*(1+3*a20/16+3*b/8)
 -5*(1-4*bt/(5*k))*b-16*bt**3/(k*th**2)*(1+15*a20/16)
 +4*(5-sp.Rational(13,2)*bt/k+4*bt**2/k**2-2*bt**3/k**3)*(a02+b/2)
 +(1-bt/k-bt/th)*3*a00/2)
mu002=(2*(at*(1-at)-bt**2*(1+1/k**2))*(1+3*a20/16+3*a11/4+3*a00/4)+at*(a11+4*a00)
 +2*bt*(1+(1-bt)/k)*(1+3*a20/16+5*a11/4+13*a00/8)+3*bt*(sp.Rational(3,4)-at)*(1+1/k)*a00
 -bt**2/(k*th)*(1+7*a20/16)-bt**2*th/k*(1-a20/16+b/4))
cum=[a20,a02,a11,a00]
def L(X):
    Xe=X.subs({c:eps*c for c in cum},simultaneous=True)
    return sp.expand(Xe.subs(eps,0)+sp.diff(Xe,eps).subs(eps,0))
rhs=[sp.Rational(2,3)*L(mu20-mu02),
     sp.Rational(4,15)*L(5*mu20-mu40/(1+a20)),
     sp.Rational(4,15)*L(5*mu02-mu04/(1+a02)),
     sp.Rational(4,9)*L(sp.Rational(3,2)*mu20+sp.Rational(3,2)*mu02-mu22/(1+a11)),
     sp.Rational(4,3)*L(mu20/2+mu02/2-mu002/(1+a11+5*a00/2))]
def stationary(A,B,K):
    sub={al:A,be:B,k:K}
    r=[sp.lambdify((th,a20,a02,a11,a00),e.subs(sub),'mpmath') for e in rhs]
    C=(1+K)/(2*K*(1+B))*((1+K)*(1-A**2)/(1+B)-(1-K)*(1-B))
    t0=mp.sqrt(1+C**2)+C
    sol=mp.findroot(lambda *x:[f(*x) for f in r],(t0,0,0,0,0))
    return [float(v) for v in sol], float(t0)
if __name__=='__main__':
    mp.mp.dps=30
    for A,B,K in [(0.9,0.0,0.4),(0.9,-0.5,0.4),(0.7,-0.575,0.4),(0.9,0.5,0.4),(0.9,-0.78,0.4),
                  (0.7,0.0,0.4),(0.5,0.3,0.4),(0.3,0.8,0.4),(0.9,0.0,2/3),(0.8,-0.3,0.1),
                  (0.0,0.0,0.4),(1.0,0.0,0.4)]:
        s,t0=stationary(A,B,K)
        print("    {%r, %r, %.17g, %.15e, %.15e, %.15e, %.15e, %.15e}," % (A,B,K,*s))
