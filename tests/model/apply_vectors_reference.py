# SPDX-License-Identifier: Apache-2.0
# Independent reference for apply_vectors_test.cpp (conventions.md §4-§6, geodesy.md "Applying a
# calibration"): prints the literal vectors of that test. Run: python3 apply_vectors_reference.py
import math
r=math.radians; d=math.degrees
def R2(p,v): c,s=math.cos(r(p)),math.sin(r(p)); return (c*v[0]-s*v[1], s*v[0]+c*v[1])
def case(name,typ,mapx,mapy,dev,model,cal,pyaw,bracket,AT):
    src={'x':dev[0],'y':dev[1]}
    X=(-1 if mapx[0]=='-' else 1)*src[mapx[1]]; Y=(-1 if mapy[0]=='-' else 1)*src[mapy[1]]
    if typ=='asin':
        u=(math.sin(r(X)),math.sin(r(Y))); uz=math.sqrt(1-u[0]**2-u[1]**2)
    else:
        n=math.sqrt(math.tan(r(X))**2+math.tan(r(Y))**2+1); u=(math.tan(r(X))/n,math.tan(r(Y))/n); uz=1/n
    if model=='additive':
        bm=-math.asin(u[0]); gm=math.asin(u[1]/math.cos(bm))
        b=bm+r(cal[0]); g=gm+r(cal[1])
        up=(-math.sin(b), math.cos(b)*math.sin(g))
        steps=f"beta_m={d(bm):.9f} gamma_m={d(gm):.9f} beta={d(b):.9f} gamma={d(g):.9f}"
    else:
        psi,kx,ky=cal
        up=R2(psi,(u[0]+math.sin(r(kx)),u[1]+math.sin(r(ky))))
        steps=f"u_P,h=R2({psi})(u_S,h+sin k)=({up[0]:.12f},{up[1]:.12f})"
    if bracket: yaw=pyaw+bracket[2]; bb=(math.sin(r(bracket[0])),math.sin(r(bracket[1])))
    else: yaw=pyaw; bb=(0,0)
    ut=R2(yaw,(up[0]+bb[0],up[1]+bb[1])); uzt=math.sqrt(1-ut[0]**2-ut[1]**2)
    xt=d(math.asin(ut[0])); yt=d(math.asin(ut[1])); tau=d(math.acos(uzt))
    t=(-ut[0]/uzt,-ut[1]/uzt); ld=d(math.atan2(t[1],t[0]))%360; la=(AT+ld)%360; tne=R2(AT,t)
    print(f"// {name}: {typ}, X={mapx} Y={mapy}, device=({dev[0]}, {dev[1]}) -> X={X}, Y={Y}")
    print(f"//   u_S=({u[0]:.12f}, {u[1]:.12f}, {uz:.12f}); {model} {cal}; {steps}")
    print(f"//   platform yaw {pyaw}, bracket {bracket}, u_T,h=({ut[0]:.12f}, {ut[1]:.12f}), A_T={AT}")
    print(f"{{\"{name}\", SensorType::{typ}_type, {{{{DeviceAxis::{mapx[1]}, {str(mapx[0]=='-').lower()}}}, {{DeviceAxis::{mapy[1]}, {str(mapy[0]=='-').lower()}}}}},")
    print(f" CalibrationModelKind::{model}, {cal[0]}, {cal[1]}, {cal[2] if len(cal)>2 else 0.0}, {pyaw}, {'true' if bracket else 'false'}, {bracket[0] if bracket else 0.0}, {bracket[1] if bracket else 0.0}, {bracket[2] if bracket else 0.0}, {AT}, {dev[0]}, {dev[1]},")
    print(f" {X}, {Y}, {xt:.10f}, {yt:.10f}, {tau:.10f}, {ld:.8f}, {la:.8f}, {t[0]:.12e}, {t[1]:.12e}, {tne[0]:.12e}, {tne[1]:.12e}}},")
T1=(0.0978,-0.2199)
M=(-1.4071,-0.0606,-0.1984)
case("asin_identity_additive",'asin','+x','+y',(1.0,0.5),'additive',T1,0.0,None,0.0)
case("asin_rot90_mounting",'asin','-y','+x',(0.8,-1.3),'mounting',M,90.0,(0.05,-0.02,0.5),30.0)
case("asin_swap_additive",'asin','+y','+x',(-2.0,0.7),'additive',T1,180.0,None,250.0)
case("asin_negboth_mounting",'asin','-x','-y',(0.3,0.9),'mounting',M,0.0,(-0.1,0.03,-0.2),315.0)
case("atan_identity_mounting",'atan','+x','+y',(1.5,-0.4),'mounting',M,0.0,None,10.0)
case("atan_rot90_additive",'atan','+y','-x',(2.5,1.1),'additive',T1,270.0,(0.02,0.02,0.0),120.0)
case("atan_swap_mounting",'atan','-y','-x',(-0.6,-1.7),'mounting',M,45.0,None,0.0)
case("atan_negboth_additive",'atan','-x','-y',(3.0,-2.0),'additive',T1,0.0,None,90.0)
