var E=Math.fround;function mn(n){let e=u=>[n[u],n[4+u],n[8+u],n[12+u]],r=e(0),t=e(1),o=e(2),s=e(3),a=(u,i)=>[E(u[0]+i[0]),E(u[1]+i[1]),E(u[2]+i[2]),E(u[3]+i[3])],c=(u,i)=>[E(u[0]-i[0]),E(u[1]-i[1]),E(u[2]-i[2]),E(u[3]-i[3])];return[a(s,r),c(s,r),a(s,t),c(s,t),o,c(s,o)]}function bn(n,e,r){for(let t of n){let o=t[0]>=0?r[0]:e[0],s=t[1]>=0?r[1]:e[1],a=t[2]>=0?r[2]:e[2],c=E(E(E(t[0]*o)+E(t[1]*s))+E(t[2]*a));if(!(E(c+t[3])>=0))return!1}return!0}function pn(n,e,r){let t=0;for(let o=0;o<3;o++){let s=Math.max(E(e[o]-n[o]),E(n[o]-r[o]),0);t=E(o===0?s*s:t+E(s*s))}return E(Math.sqrt(t))}function ie(n){return E(n*E(E(Math.PI)/180))}function vn(n){return E(E(n.height_px)/E(2*E(Math.tan(E(ie(n.fov_y_deg)*.5)))))}var rt=class n{a=[];static less(e,r){return e[0]<r[0]||e[0]===r[0]&&e[1]>r[1]}push(e){let r=this.a;r.push(e);let t=r.length-1;for(;t>0;){let o=t-1>>1;if(!n.less(r[o],r[t]))break;[r[o],r[t]]=[r[t],r[o]],t=o}}pop(){let e=this.a;if(e.length===0)return;let r=e[0],t=e.pop();if(e.length>0){e[0]=t;let o=0;for(;;){let s=2*o+1,a=s+1,c=o;if(s<e.length&&n.less(e[c],e[s])&&(c=s),a<e.length&&n.less(e[c],e[a])&&(c=a),c===o)break;[e[c],e[o]]=[e[o],e[c]],o=c}}return r}};function ot(n,e,r,t,o){let s={draw:[],wanted:[],touched:[],culled_nodes:0,drawn_splats:0,working_set_bytes:0};if(n.length===0)return s;let a=_=>t[_]===!0,c=_=>o[_]===!0,u=_=>n[_].bytes+r.node_overhead,i=mn(e.view_proj),p=_=>bn(i,n[_].bounds_min,n[_].bounds_max),x=vn(e),w=e.eye,f=_=>{let y=pn(w,_.bounds_min,_.bounds_max);return[y<=0?1/0:E(E(_.geometric_error*x)/y),y]},m=(_,y,I)=>{c(_)||s.wanted.push({node:_,sse_px:y,distance:I})},b=n[0],h=f(b);if(!p(0))s.culled_nodes=1;else if(!a(0))m(0,h[0],h[1]);else{s.touched.push(0);let _=b.splat_count,y=u(0),I=new rt;b.child_count>0?I.push([h[0],0]):s.draw.push(0);let R=[];for(let M=I.pop();M!==void 0;M=I.pop()){let[T,O]=M,L=n[O];if(T<=r.sse_px){s.draw.push(O);continue}R.length=0;for(let S=L.first_child;S<L.first_child+L.child_count&&S<n.length;S++)p(S)&&R.push(S);let B=0,F=0;for(let S of R)B+=n[S].splat_count,F+=u(S);if(R.some(c)){s.draw.push(O);continue}let U=L.splat_count,$=R.every(a),P=$?B:Math.max(B,U);if(_-U+P>r.splats||y+F>r.bytes){s.draw.push(O);continue}_=_-U+P,y+=F,s.culled_nodes+=L.child_count-R.length;for(let S of R)if(a(S))s.touched.push(S);else{let[ee,He]=f(n[S]);m(S,Math.max(ee,T),He)}if($)for(let S of R)n[S].child_count>0?I.push([f(n[S])[0],S]):s.draw.push(S);else s.draw.push(O)}s.working_set_bytes=y}return s.drawn_splats=s.draw.reduce((_,y)=>_+n[y].splat_count,0),s.wanted.sort((_,y)=>y.sse_px-_.sse_px||_.distance-y.distance),s}var hn=56;function St(n,e){return n.map(r=>({level:r.level,bounds_min:r.boundsMin,bounds_max:r.boundsMax,geometric_error:r.geometricError,splat_count:r.splatCount,first_child:r.firstChild,child_count:r.childCount,bytes:r.splatCount*hn+(e===null?0:Math.ceil(r.splatCount*e/4)*4)}))}var l=Math.fround,be=40,gn=30,xn=-35,V=(n,e)=>[l(n[0]+e[0]),l(n[1]+e[1]),l(n[2]+e[2])],J=(n,e)=>[l(n[0]-e[0]),l(n[1]-e[1]),l(n[2]-e[2])],D=(n,e)=>[l(n[0]*e),l(n[1]*e),l(n[2]*e)],me=(n,e)=>l(l(l(n[0]*e[0])+l(n[1]*e[1]))+l(n[2]*e[2])),Y=(n,e)=>[l(l(n[1]*e[2])-l(e[1]*n[2])),l(l(n[2]*e[0])-l(e[2]*n[0])),l(l(n[0]*e[1])-l(e[0]*n[1]))],z=n=>l(Math.sqrt(me(n,n))),W=n=>D(n,l(1/z(n)));function wn(n,e){let r=new Float32Array(16);for(let t=0;t<4;t++)for(let o=0;o<4;o++){let s=l(n[o]*e[4*t]);for(let a=1;a<4;a++)s=l(s+l(n[4*a+o]*e[4*t+a]));r[4*t+o]=s}return r}function st(n){let e=W(J(n.target,n.eye)),r=W(Y(e,n.up)),t=Y(r,e);return new Float32Array([r[0],t[0],-e[0],0,r[1],t[1],-e[1],0,r[2],t[2],-e[2],0,-me(n.eye,r),-me(n.eye,t),me(n.eye,e),1])}function yn(n,e,r){let t=D(V(e,r),.5),o=Math.max(l(z(J(r,e))*.5),l(1e-6)),s=z(J(t,n.eye)),a=l(l(s+o)*l(1.01));return[l(Math.max(l(s-o),l(a*l(1e-4)))*l(.99)),a]}function An(n,e,r,t){let o=l(ie(n)*.5),s=l(l(Math.cos(o))/l(Math.sin(o))),a=l(s/e),c=l(t/l(r-t));return new Float32Array([a,0,0,0,0,s,0,0,0,0,c,-1,0,0,l(c*r),0])}function it(n,e,r,t){let[o,s]=yn(n,r,t);return wn(An(n.fovYDeg,e,o,s),st(n))}function Mt(n){switch(n){case 5:return[[0,0,-1],[0,-1,0]];case 3:return[[0,-1,0],[0,0,1]];case 6:return[[0,1,0],[0,0,-1]];case 1:return[[0,0,-1],[1,0,0]];case 4:return[[0,0,1],[-1,0,0]];default:return[[0,0,1],[0,1,0]]}}function Ot(n,e=gn){let[r,t]=Mt(n),o=Y(t,r),s=ie(e),a=ie(xn);return[V(D(V(D(r,l(Math.cos(a))),D(o,l(Math.sin(a)))),l(Math.cos(s))),D(t,l(Math.sin(s)))),t]}function Bt(n,e,r,t,o){let s=D(V(n,e),.5),a=Math.max(l(z(J(e,n))*.5),l(1e-6)),c=ie(be),u=l(Math.atan(l(l(Math.tan(l(c*.5)))*Math.max(r,l(.001))))),i=Math.min(l(c*.5),u),p=l(a/l(Math.sin(i))),x=z(t)>0?W(t):[0,0,1];return{eye:V(s,D(x,p)),target:s,up:o,fovYDeg:be}}function Lt(n,e,r,t){let[o,s]=Ot(t);return Bt(n,e,r,o,s)}function at(n,e,r,t,o=be){let[s,a]=Ot(t),c=W(s),u=[-c[0],-c[1],-c[2]],i=W(Y(u,a)),p=Y(i,u),x=Math.tan(o*Math.PI/360),w=x*r,f=[(n[0]+e[0])/2,(n[1]+e[1])/2,(n[2]+e[2])/2],m=[];for(let T=0;T<8;T++)m.push([T&1?e[0]:n[0],T&2?e[1]:n[1],T&4?e[2]:n[2]]);let b=m.map(T=>{let O=[T[0]-f[0],T[1]-f[1],T[2]-f[2]],L=B=>O[0]*B[0]+O[1]*B[1]+O[2]*B[2];return[L(i),L(p),L(c)]}),h=.98,_=0,y=0,I=1e-6;for(let T=0;T<32;T++){I=1e-6;for(let[U,$,P]of b)I=Math.max(I,P+Math.abs(U-_)/(w*h),P+Math.abs($-y)/(x*h));let O=1/0,L=-1/0,B=1/0,F=-1/0;for(let[U,$,P]of b){let S=I-P;O=Math.min(O,(U-_)/S),L=Math.max(L,(U-_)/S),B=Math.min(B,($-y)/S),F=Math.max(F,($-y)/S)}_+=(O+L)/2*I,y+=(B+F)/2*I}let R=[l(f[0]+i[0]*_+p[0]*y),l(f[1]+i[1]*_+p[1]*y),l(f[2]+i[2]*_+p[2]*y)];return{eye:[l(R[0]+c[0]*I),l(R[1]+c[1]*I),l(R[2]+c[2]*I)],target:R,up:a,fovYDeg:o}}function Nt(n,e,r,t){let[o,s]=Mt(t);return Bt(n,e,r,s,[-o[0],-o[1],-o[2]])}function Rt(n,e,r){let t=Math.cos(r),o=Math.sin(r),s=e[0]*n[0]+e[1]*n[1]+e[2]*n[2],a=[e[1]*n[2]-e[2]*n[1],e[2]*n[0]-e[0]*n[2],e[0]*n[1]-e[1]*n[0]];return[n[0]*t+a[0]*o+e[0]*s*(1-t),n[1]*t+a[1]*o+e[1]*s*(1-t),n[2]*t+a[2]*o+e[2]*s*(1-t)]}function Ut(n,e,r){let t=W(n.up),o=J(n.eye,n.target),s=Rt(o,t,-e),a=Y(s,t);a=z(a)>0?W(a):[1,0,0];let c=W(s),u=Math.acos(Math.min(1,Math.max(-1,me(c,t)))),i=.01,p=Math.min(Math.PI-i,Math.max(i,u-r)),x=Rt(s,a,u-p);n.eye=V(n.target,x.map(l))}function ct(n,e){n.eye=V(n.target,D(J(n.eye,n.target),e))}function ut(n,e,r){let t=J(n.target,n.eye),o=z(t),s=D(t,1/o),a=W(Y(s,n.up)),c=Y(a,s),u=2*o*Math.tan(n.fovYDeg*Math.PI/360),i=V(D(a,-e*u),D(c,r*u));n.eye=V(n.eye,i),n.target=V(n.target,i)}function Ct(n,e,r){let t={...r},o=a=>[l(a[0]-e[0]),l(a[1]-e[1]),l(a[2]-e[2])];if(n.eye&&(t.eye=o(n.eye)),n.target&&(t.target=o(n.target)),n.up&&(t.up=n.up.map(l)),n.fov!==void 0){if(!(n.fov>0&&n.fov<180))throw new Error(`fov wants degrees strictly between 0 and 180, got ${n.fov}`);t.fovYDeg=l(n.fov)}let s=J(t.target,t.eye);if(z(s)<1e-12||z(Y(s,t.up))<1e-12*z(s))throw new Error("eye, target and up: the eye must differ from the target and up must not be parallel to the view direction");return t}function pe(n,e=n.canvas){let r=n.canvas;r.style.touchAction="none",r.tabIndex<0&&(r.tabIndex=0);let t=new Map,o="orbit",s=null,a=()=>{let[b,h]=[...t.values()];return{d:Math.hypot(b.x-h.x,b.y-h.y),mx:(b.x+h.x)/2,my:(b.y+h.y)/2}},c=b=>{r.setPointerCapture(b.pointerId),t.set(b.pointerId,{x:b.clientX,y:b.clientY}),o=b.button===2||b.shiftKey?"pan":"orbit",s=t.size===2?a():null,r.focus()},u=b=>{let h=t.get(b.pointerId),_=n.camera;if(!h||!_)return;let y=b.clientX-h.x,I=b.clientY-h.y;h.x=b.clientX,h.y=b.clientY;let R=Math.max(1,r.clientHeight);if(t.size>=2&&s){let M=a();M.d>0&&s.d>0&&ct(_,s.d/M.d),ut(_,(M.mx-s.mx)/R,(M.my-s.my)/R),s=M}else o==="pan"?ut(_,y/R,I/R):Ut(_,y*.01,I*.01);n.invalidate()},i=b=>{t.delete(b.pointerId),s=t.size===2?a():null},p=b=>{let h=n.camera;if(!h)return;b.preventDefault();let _=b.deltaMode===1?b.deltaY:b.deltaY/100;ct(h,Math.pow(.9,-_)),n.invalidate()},x=b=>{let h=b;if(h.ctrlKey||h.metaKey||h.altKey)return;let _=h.target;if(!(_&&(_.tagName==="INPUT"||_.tagName==="SELECT"||_.tagName==="TEXTAREA"))){switch(h.key.toLowerCase()){case"r":n.resetView();break;case"t":n.topView();break;case"c":n.cycleColor();break;case"h":n.halfSplats=!n.halfSplats,n.invalidate();break;default:return}n.dispatchEvent(new CustomEvent("viewchange"))}},w=b=>b.preventDefault(),f=()=>n.resize();r.addEventListener("pointerdown",c),r.addEventListener("pointermove",u),r.addEventListener("pointerup",i),r.addEventListener("pointercancel",i),r.addEventListener("wheel",p,{passive:!1}),r.addEventListener("contextmenu",w),e.addEventListener("keydown",x);let m=typeof ResizeObserver=="function"?new ResizeObserver(f):null;return m?.observe(r),()=>{r.removeEventListener("pointerdown",c),r.removeEventListener("pointermove",u),r.removeEventListener("pointerup",i),r.removeEventListener("pointercancel",i),r.removeEventListener("wheel",p),r.removeEventListener("contextmenu",w),e.removeEventListener("keydown",x),m?.disconnect()}}var X=(1n<<64n)-1n,qt=0x9e3779b1n,Tn=0x85ebca77n,En=0xc2b2ae3dn,Le=0x9e3779b185ebca87n,$t=0xc2b2ae3d27d4eb4fn,Vt=0x165667b19e3779f9n,In=0x85ebca77c2b2ae63n,Sn=0x27d4eb2f165667c5n,Rn=0x165667919e3779f9n,Gt=0x9fb21c651e98df25n,Ne=new Uint8Array([184,254,108,57,35,164,75,190,124,1,129,44,247,33,173,28,222,212,109,233,131,144,151,219,114,64,164,164,183,179,103,31,203,121,230,78,204,192,229,120,130,90,208,125,204,255,114,33,184,8,70,116,247,67,36,142,224,53,144,230,129,58,38,76,60,40,82,187,145,195,0,203,136,208,101,139,27,83,46,163,113,100,72,151,162,13,249,78,56,25,239,70,169,222,172,216,168,250,118,63,227,156,52,63,249,220,187,199,199,11,79,29,138,81,224,75,205,180,89,49,200,159,126,201,217,120,115,100,234,197,172,131,52,211,235,195,197,129,160,255,250,19,99,235,23,13,221,81,183,240,218,73,211,22,85,38,41,212,104,158,43,22,190,88,125,71,161,252,143,248,184,209,122,208,49,206,69,203,58,143,149,22,4,40,175,215,251,202,187,75,64,126]),ae=new DataView(Ne.buffer),_t=new Uint32Array(48);for(let n=0;n<48;n++)_t[n]=ae.getUint32(4*n,!0);var Z=64,zt=(Ne.length-Z)/8,Oe=Z*zt;function Ue(n,e){return n.getBigUint64(e,!0)}function Be(n,e){return BigInt(n.getUint32(e,!0))}function C(n){return ae.getBigUint64(n,!0)}function j(n,e){return n*e&X}function dt(n,e){let r=n*e;return r&X^r>>64n}function Dt(n,e){return(n<<e|n>>64n-e)&X}function Pt(n){return(n&0xffn)<<24n|(n&0xff00n)<<8n|n>>8n&0xff00n|n>>24n&0xffn}function Mn(n){return Pt(n&0xffffffffn)<<32n|Pt(n>>32n)}function kt(n){return n^=n>>33n,n=j(n,$t),n^=n>>29n,n=j(n,Vt),n^n>>32n}function ve(n){return n^=n>>37n,n=j(n,Rn),n^n>>32n}function On(n,e){return n^=Dt(n,49n)^Dt(n,24n),n=j(n,Gt),n^=(n>>35n)+BigInt(e),n=j(n,Gt),n^n>>28n}function k(n,e,r){return dt(Ue(n,e)^C(r),Ue(n,e+8)^C(r+8))}function Bn(n,e,r,t){let o=r&65535,s=r>>>16,a=t&65535,c=t>>>16,u=s*a+o*c,i=o*a+u%65536*65536,p=s*c+Math.floor(u/65536)+Math.floor(i/4294967296);i=i>>>0;let x=n[2*e]+i;n[2*e]=x>>>0,n[2*e+1]=n[2*e+1]+p+(x>4294967295?1:0)>>>0}function lt(n,e,r,t){for(let o=0;o<8;o++){let s=e.getUint32(r+8*o,!0),a=e.getUint32(r+8*o+4,!0),c,u;(t&3)===0?(c=(s^_t[(t>>2)+2*o])>>>0,u=(a^_t[(t>>2)+2*o+1])>>>0):(c=(s^ae.getUint32(t+8*o,!0))>>>0,u=(a^ae.getUint32(t+8*o+4,!0))>>>0);let i=o^1,p=n[2*i]+s;n[2*i]=p>>>0,n[2*i+1]=n[2*i+1]+a+(p>4294967295?1:0)>>>0,Bn(n,o,c,u)}}function ft(n,e){return BigInt(n[2*e+1])<<32n|BigInt(n[2*e])}function Xt(n,e,r){n[2*e]=Number(r&0xffffffffn),n[2*e+1]=Number(r>>32n)}function Ln(n,e){for(let r=0;r<8;r++){let t=ft(n,r);t^=t>>47n,t^=C(e+8*r),Xt(n,r,j(t,qt))}}function Nn(n,e){let r=new Uint32Array(16);[En,Le,$t,Vt,In,Tn,Sn,qt].forEach((c,u)=>Xt(r,u,c));let o=Math.floor((e-1)/Oe);for(let c=0;c<o;c++){for(let u=0;u<zt;u++)lt(r,n,c*Oe+u*Z,u*8);Ln(r,Ne.length-Z)}let s=Math.floor((e-1-Oe*o)/Z);for(let c=0;c<s;c++)lt(r,n,o*Oe+c*Z,c*8);lt(r,n,e-Z,Ne.length-Z-7);let a=j(BigInt(e),Le);for(let c=0;c<4;c++){let u=11+16*c;a=a+dt(ft(r,2*c)^C(u),ft(r,2*c+1)^C(u+8))&X}return ve(a)}function he(n){let e=n.length,r=new DataView(n.buffer,n.byteOffset,n.byteLength);if(e===0)return kt(C(56)^C(64));if(e<=3){let t=n[0],o=n[e>>1],s=n[e-1],a=BigInt((t<<16|o<<24|s|e<<8)>>>0),c=(Be(ae,0)^Be(ae,4))&X;return kt(a^c)}if(e<=8){let t=Be(r,0),o=Be(r,e-4),s=C(8)^C(16),a=o+(t<<32n)&X;return On(a^s,e)}if(e<=16){let t=Ue(r,0)^(C(24)^C(32)),o=Ue(r,e-8)^(C(40)^C(48)),s=BigInt(e)+Mn(t)+o+dt(t,o)&X;return ve(s)}if(e<=128){let t=j(BigInt(e),Le);return e>32&&(e>64&&(e>96&&(t+=k(r,48,96),t+=k(r,e-64,112)),t+=k(r,32,64),t+=k(r,e-48,80)),t+=k(r,16,32),t+=k(r,e-32,48)),t+=k(r,0,0),t+=k(r,e-16,16),ve(t&X)}if(e<=240){let t=j(BigInt(e),Le),o=Math.floor(e/16);for(let s=0;s<8;s++)t+=k(r,16*s,16*s);t=ve(t&X);for(let s=8;s<o;s++)t+=k(r,16*s,16*(s-8)+3);return t+=k(r,e-16,119),ve(t&X)}return Nn(r,e)}var Qt=[137,79,83,80,76,65,84,10],Ht=2,Un=0,xe=128,De=32,pt=256,mt=96,Ce=32,Fe=56,Wt=252,Yt=12,jt=64,Kt=1<<20,vt=64,Cn=1,ht=2,Fn=3,Gn=4,K=class extends Error{constructor(e){super(e),this.name="FormatError"}};function Zt(n){switch(n){case 1:return[1,0,0];case 2:return[0,1,0];case 3:return[0,0,1];case 4:return[-1,0,0];case 5:return[0,-1,0];case 6:return[0,0,-1];default:return null}}var Dn={1:1,2:2,3:4,4:1,5:2,6:4,7:4};function Jt(n){return Math.ceil(n/vt)*vt}function en(n){if(n.length<xe)return null;let e=new DataView(n.buffer,n.byteOffset,n.byteLength),r=e.getUint32(12,!0),t=Math.min(e.getUint32(20,!0),pt),o=r+De*t;if(n.length<o)return o;let s=o;for(let a=0;a<t;a++){let c=r+De*a;if(e.getUint32(c,!0)===ht)continue;let i=Number(e.getBigUint64(c+8,!0)+e.getBigUint64(c+16,!0));s=Math.max(s,i)}return s}function Ge(n,e){return n.getFloat32(e,!0)}function ce(n,e){return[Ge(n,e),Ge(n,e+4),Ge(n,e+8)]}function ue(n,e,r){let t=n.getBigUint64(e,!0);if(t>BigInt(Number.MAX_SAFE_INTEGER))throw new K(`${r} ${t} (byte ${e}) is beyond 2^53`);return Number(t)}function ge(n,e,r,t){for(let o=e;o<r;o++)if(n[o]!==0)throw new K(`${t} is not zero (byte ${o})`)}function bt(n,e,r){for(let t=0;t<3;t++){let o=n[t],s=e[t];if(!Number.isFinite(o)||!Number.isFinite(s))throw new K(`${r} ${n}..${e} are not finite`);if(o>s)throw new K(`${r} min ${n} exceed max ${e} on axis ${t}`);if(!Number.isFinite(Math.fround(s-o)))throw new K(`${r} ${n}..${e} have an extent overflowing f32`)}}function le(n){return"0x"+n.toString(16).padStart(16,"0")}function gt(n){let e=d=>{throw new K(d)};n.length===0&&e("the file is empty");let r=Math.min(n.length,Qt.length);for(let d=0;d<r;d++)n[d]!==Qt[d]&&e("not an .osplat file (bad magic)");n.length<xe&&e(`truncated: ${n.length} bytes, the header needs 128`);let t=new DataView(n.buffer,n.byteOffset,n.byteLength),o=t.getUint16(8,!0),s=t.getUint16(10,!0);o===1&&e(`this is an .osplat v${o}.${s} file; this player reads v2 files only. Re-bake it from its source scan: \`octabake bake SCAN -o OUT.osplat\``),o!==Ht&&e(`unsupported version ${o}.${s} (this player reads v${Ht})`);let a=s<=Un,c=t.getUint32(12,!0);(a?c!==xe:c<xe||c%8!==0)&&e(`header_bytes ${c} (expected ${xe} for v${o}.${s})`);let u=t.getUint32(20,!0);u>pt&&e(`section_count ${u} exceeds ${pt}`);let i=c+De*u;n.length<i&&e(`truncated: the section table ends at ${i}`);let p=n.slice(0,i);p.fill(0,120,128);let x=t.getBigUint64(120,!0),w=he(p);x!==w&&e(`header checksum mismatch: stored ${le(x)}, computed ${le(w)}`);let f=ue(t,24,"file_length"),m=t.getUint32(16,!0);a&&m!==0&&e(`header flags ${m} are undefined in v2.0 (byte 16)`);let b=ue(t,32,"splat_count"),h=t.getUint32(40,!0),_=t.getUint32(44,!0);h===0&&e("node_count must be at least 1"),(_===0||_>Kt)&&e(`max_node_splats ${_}, expected 1..=${Kt}`);let y=[t.getFloat64(48,!0),t.getFloat64(56,!0),t.getFloat64(64,!0)];y.every(Number.isFinite)||e(`origin ${y} is not finite`);let I=ce(t,72),R=ce(t,84);bt(I,R,"header bounds");let M=t.getUint16(96,!0);M!==Fe&&e(`record_bytes ${M}, expected ${Fe}`);let T=t.getUint16(98,!0);T>Wt&&e(`attribute_stride ${T} bytes, at most ${Wt}`);let O=n[100];(O===0||O>jt)&&e(`level_count ${O}, expected 1..=${jt}`);let L=n[101];L>6&&(a&&e(`up_axis ${L}, expected 0..=6`),L=0);let B=t.getUint32(104,!0);B>Yt&&e(`attribute_count ${B}, at most ${Yt}`),a&&(ge(n,102,104,"header reserved field"),ge(n,108,120,"header reserved field"));let F=[],U=i;for(let d=0;d<u;d++){let A=c+d*De,g={kind:t.getUint32(A,!0),offset:ue(t,A+8,`section ${d} offset`),length:ue(t,A+16,`section ${d} length`),checksum:t.getBigUint64(A+24,!0)};a&&ge(n,A+4,A+8,`section ${d} reserved field`),g.offset%vt!==0&&e(`section ${d} (kind ${g.kind}) offset ${g.offset} is not a multiple of 64`);let v=g.offset+g.length;v>f&&e(`section ${d} (kind ${g.kind}) ends at ${v}, beyond the file's ${f} bytes`),g.offset<U&&e(`section ${d} (kind ${g.kind}) overlaps what precedes it`),g.offset>Jt(U)&&e(`a hole before section ${d} (kind ${g.kind})`),g.offset<=n.length&&ge(n,U,g.offset,`padding before section ${d}`),g.kind===ht&&g.checksum!==0n&&e(`section ${d} (node data) checksum field must be 0`),g.length===0&&e(`section ${d} (kind ${g.kind}) has length 0`),F.some(ne=>ne.kind===g.kind)&&e(`section ${d}: kind ${g.kind} appears twice`),a&&(g.kind<1||g.kind>4)&&e(`section ${d}: unknown kind ${g.kind} in a v${o}.${s} file`),U=v,F.push(g)}U!==f&&e(`a hole at the end of the file: ${U}..${f}`);let $=d=>F.find(A=>A.kind===d),P=(d,A)=>$(d)??e(`the ${A} section is missing`),S=P(Cn,"node table"),ee=P(ht,"node data"),He=P(Gn,"metadata"),Ae=$(Fn);S.length!==h*mt&&e(`node table length ${S.length}, expected ${h*mt}`);let We=(d,A)=>{d.offset+d.length>n.length&&e(`truncated: the ${A} ends at ${d.offset+d.length}, only ${n.length} bytes read`);let g=n.subarray(d.offset,d.offset+d.length),v=he(g);return v!==d.checksum&&e(`${A} checksum mismatch: stored ${le(d.checksum)}, computed ${le(v)}`),g},Te=[];if(!Ae)B!==0&&e(`${B} attributes but no attribute table`);else{Ae.length!==B*Ce&&e(`attribute table length ${Ae.length}, expected ${B*Ce}`);let d=We(Ae,"attribute table"),A=0;for(let g=0;g<B;g++){let v=d.subarray(g*Ce,(g+1)*Ce),ne=v.subarray(0,16).indexOf(0),re=ne<0?16:ne,N=v.subarray(0,re);re>=1&&re<=15&&v.subarray(re,16).every(H=>H===0)&&N.every(H=>H>=97&&H<=122||H>=48&&H<=57||H===95)||e(`attribute ${g}: a bad name (expected 1-15 characters of [a-z0-9_])`);let et=String.fromCharCode(...N);Te.some(H=>H.name===et)&&e(`attribute ${g}: ${et} declared twice`);let tt=v[16],nt=Dn[tt]??e(`attribute ${g}: type code ${tt}, expected 1..=7`),de=v[17];(de<1||de>64)&&e(`attribute ${g}: count ${de}, expected 1..=64`);let Me=v[18]|v[19]<<8;a&&ge(v,20,32,`attribute ${g} reserved field`);let It=Math.ceil(A/nt)*nt;Me!==It&&e(`attribute ${g}: offset ${Me}, expected ${It}`),A=Me+nt*de,Te.push({name:et,type:tt,count:de,offset:Me})}T!==Math.ceil(A/4)*4&&e(`attribute_stride ${T}, but the attributes end at byte ${A}`)}Te.length===0&&T!==0&&e(`attribute_stride ${T} without attributes`);let fe=We(S,"node table"),G=new DataView(fe.buffer,fe.byteOffset,fe.byteLength),fn=Fe+T,Et=[],Ye=new Int32Array(h).fill(-1),te=1,se=0,Ee=ee.offset,Ie=0,je=[1/0,1/0,1/0],Ke=[-1/0,-1/0,-1/0],Je=ee.offset+ee.length;for(let d=0;d<h;d++){let A=d*mt,g=N=>e(`node ${d}: ${N}`),v={boundsMin:ce(G,A),geometricError:Ge(G,A+12),boundsMax:ce(G,A+16),splatCount:G.getUint32(A+28,!0),quantMin:ce(G,A+32),level:fe[A+44],childCount:G.getUint16(A+46,!0),quantMax:ce(G,A+48),firstChild:G.getUint32(A+60,!0),firstSplat:ue(G,A+64,`node ${d} first_splat`),dataOffset:ue(G,A+72,`node ${d} data_offset`),checksum:G.getBigUint64(A+80,!0),blockBytes:0};if(v.blockBytes=v.splatCount*fn,a&&(fe[A+45]!==0||G.getBigUint64(A+88,!0)!==0n)&&g("flags or reserved field not zero"),(v.splatCount===0||v.splatCount>_)&&g(`splat count ${v.splatCount} outside 1..=${_}`),Ie=Math.max(Ie,v.splatCount),v.level>=O&&g(`level ${v.level} but the file has ${O} levels`),d===0&&v.level+1!==O&&g(`the root has level ${v.level} but the file has ${O} levels`),d>0&&v.level>=Ye[d]&&g(`level ${v.level} is not below its parent's level ${Ye[d]}`),Number.isFinite(v.geometricError)&&v.geometricError>0||g(`geometric error ${v.geometricError} is not finite and positive`),bt(v.boundsMin,v.boundsMax,`node ${d} bounds`),bt(v.quantMin,v.quantMax,`node ${d} quantization box`),v.childCount===0)v.firstChild!==0&&g(`first child ${v.firstChild} but no children`);else{(v.firstChild!==te||v.firstChild<=d)&&g(`first child ${v.firstChild}, expected ${te}`);let N=te+v.childCount;N>h&&g(`children ${v.firstChild}..${N} exceed the ${h} nodes`);for(let Re=te;Re<N;Re++)Ye[Re]=v.level;te=N}v.firstSplat!==se&&g(`first splat ${v.firstSplat}, but the previous nodes end at ${se}`),se+=v.splatCount,se>b&&g(`splats exceed the file's ${b}`);let ne=Jt(Ee);v.dataOffset!==ne&&g(`data offset ${v.dataOffset}, expected ${ne}`);let re=v.dataOffset+v.blockBytes;re>Je&&g(`data run past the node data section (ends at ${Je})`),Ee=re;for(let N=0;N<3;N++)je[N]=Math.min(je[N],v.boundsMin[N]),Ke[N]=Math.max(Ke[N],v.boundsMax[N]);Et.push(v)}te!==h&&e(`the tree reaches ${te} of ${h} nodes`),se!==b&&e(`splat_count ${b}, but the nodes hold ${se}`),Ie!==_&&e(`max_node_splats ${_}, but the largest node holds ${Ie}`),Ee!==Je&&e(`node data length ${ee.length}, the nodes end at ${Ee}`);for(let d=0;d<3;d++)(je[d]!==I[d]||Ke[d]!==R[d])&&e(`header bounds ${I}..${R} are not the union of the node bounds`);let dn=We(He,"metadata"),Ze;try{Ze=new TextDecoder("utf-8",{fatal:!0}).decode(dn)}catch{return e("metadata is not UTF-8")}let Se;try{Se=JSON.parse(Ze)}catch(d){return e(`metadata is not JSON: ${String(d)}`)}return(Se===null||typeof Se!="object"||Array.isArray(Se))&&e("metadata is not a JSON object"),{version:[o,s],fileLength:f,splatCount:b,maxNodeSplats:_,levelCount:O,upAxis:L,origin:y,boundsMin:I,boundsMax:R,attributeStride:T,sections:F,attributes:Te,metadata:Ze,nodes:Et,dataOffset:ee.offset}}function xt(n,e,r){let t=n.nodes[e];if(r.length!==t.blockBytes)return`node ${e}: ${r.length} bytes read, its block has ${t.blockBytes} (the file is truncated)`;let o=he(r);if(o!==t.checksum)return`node ${e} (level ${t.level}, splats ${t.firstSplat}..${t.firstSplat+t.splatCount}): checksum mismatch, stored ${le(t.checksum)}, computed ${le(o)}`;let s=new DataView(r.buffer,r.byteOffset,r.byteLength);for(let a=0;a<t.splatCount;a++)if((s.getUint32(a*Fe+12,!0)>>>18&4095)>>>4===255)return`node ${e} (level ${t.level}): splat ${t.firstSplat+a} has a non-finite scale`;return null}var we=new Uint16Array([0,1,2,0,2,3,0,3,4,0,4,5,0,5,6,0,6,7,0,7,8,0,8,1]),ye=208,tn=32,q=8,_e=4,wt=[.62,.6,.56];function Pe(n,e=n.viewProj){let r=new ArrayBuffer(ye),t=new Float32Array(r),o=new Uint32Array(r);return t.set(e,0),t.set(n.view,16),t.set([n.eye[0],n.eye[1],n.eye[2],1],32),t.set([wt[0],wt[1],wt[2],1],36),o[40]=n.mode,o[41]=n.halfSplats?1:0,o[42]=n.colorMode,o[43]=n.attrMask,t.set([n.up[0],n.up[1],n.up[2],0],44),t.set([n.ramp[0],n.ramp[1],n.ramp[2],0],48),r}function ke(n){let[e,r]=[n.quantMin,n.quantMax];return new Float32Array([e[0],e[1],e[2],0,r[0],r[1],r[2],0])}function qe(n){return n.records.byteLength+(n.attrs?.byteLength??0)}var nn=`#version 300 es

precision highp float;
precision highp int;

struct Globals {
    mat4x4 view_proj;
    mat4x4 view;
    vec4 eye;
    vec4 base_color;
    uint mode;
    uint half_splats;
    uint color_mode;
    uint attr_mask;
    vec4 up;
    vec4 ramp;
};
struct Node {
    vec4 quant_min;
    vec4 quant_max;
};
struct SplatRecord {
    uvec4 w0_;
    uvec4 w1_;
    uvec4 w2_;
    uvec2 w3_;
};
struct VertexOutput {
    vec4 clip;
    vec3 world_pos;
    vec3 normal;
    vec3 centre_normal;
    float centre_weight;
    vec4 color;
};
struct Decoded {
    vec3 position;
    vec3 normal;
    vec3 centre_normal;
};
const uint SHADING_LIT = 0u;
const uint SHADING_WORLD_NORMALS = 1u;
const uint SHADING_VIEW_NORMALS = 2u;
const uint COLOR_MODE_RGB = 0u;
const uint COLOR_MODE_INTENSITY = 1u;
const uint COLOR_MODE_CLASSIFICATION = 2u;
const uint COLOR_MODE_ELEVATION = 3u;
const uint COLOR_MODE_NORMAL = 4u;
const uint COLOR_MODE_NONE = 5u;
const uint ATTR_RGBA = 1u;
const uint ATTR_INTENSITY = 2u;
const uint ATTR_CLASSIFICATION = 4u;
const uint RECORD_WORDS = 14u;
const uint BIT_POSITION[3] = uint[3](0u, 21u, 42u);
const uint POSITION_BITS[3] = uint[3](21u, 21u, 22u);
const vec3 POSITION_MAX = vec3(2097151.0, 2097151.0, 4194303.0);
const uint BIT_QUAT_IDX = 64u;
const uint QUAT_IDX_BITS = 2u;
const uint BIT_QUAT = 66u;
const uint QUAT_BITS = 16u;
const float QUAT_MAX = 32767.0;
const float QUAT_SCALE = 0.70710677;
const uint BIT_SCALE = 114u;
const uint SCALE_BITS = 12u;
const uint SCALE_SHIFT = 19u;
const uint BIT_OMEGA = 126u;
const uint OMEGA_BITS = 13u;
const float OMEGA_MAX = 8191.0;
const uint BIT_LIFT_RANGE = 178u;
const uint LIFT_RANGE_BITS = 4u;
const uint BIT_LIFT = 182u;
const uint LIFT_BITS = 13u;
const float LIFT_MAX = 4095.0;
const uint BIT_NORMAL = 286u;
const uint NORMAL_BITS = 9u;
const float NORMAL_MAX = 255.0;
const float LIFT_RANGE[16] = float[16](2.0, 1.5874012, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026, 0.31498027, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625);
const float S = 0.41421357;

layout(std140) uniform Globals_block_0Vertex { Globals _group_0_binding_0_vs; };

layout(std140) uniform Node_block_1Vertex { Node _group_1_binding_0_vs; };

layout(location = 0) in uvec4 _p2vs_location0;
layout(location = 1) in uvec4 _p2vs_location1;
layout(location = 2) in uvec4 _p2vs_location2;
layout(location = 3) in uvec2 _p2vs_location3;
smooth out vec3 _vs2fs_location0;
smooth out vec3 _vs2fs_location1;
flat out vec3 _vs2fs_location2;
smooth out float _vs2fs_location3;
smooth out vec4 _vs2fs_location4;

uint get_bits(inout uint w[14], uint bit, uint width) {
    uint v = 0u;
    bool local = false;
    uint i = (bit >> 5u);
    uint s = (bit & 31u);
    uint _e8 = w[i];
    v = (_e8 >> s);
    if ((s != 0u)) {
        local = ((s + width) > 32u);
    } else {
        local = false;
    }
    bool _e19 = local;
    if (_e19) {
        uint _e20 = v;
        uint _e24 = w[(i + 1u)];
        v = (_e20 | (_e24 << (32u - s)));
    }
    if ((width == 32u)) {
        uint _e31 = v;
        return _e31;
    }
    uint _e32 = v;
    return (_e32 & ((1u << width) - 1u));
}

int get_signed(inout uint w_1[14], uint bit_1, uint width_1) {
    uint _e3 = get_bits(w_1, bit_1, width_1);
    return (int((_e3 << (32u - width_1))) >> (32u - width_1));
}

mat3x3 decode_frame(inout uint w_2[14]) {
    vec4 q = vec4(0.0);
    uint _e3 = get_bits(w_2, BIT_QUAT_IDX, QUAT_IDX_BITS);
    int _e6 = get_signed(w_2, BIT_QUAT, QUAT_BITS);
    float a = (max((float(_e6) / QUAT_MAX), -1.0) * QUAT_SCALE);
    int _e16 = get_signed(w_2, 82u, QUAT_BITS);
    float b = (max((float(_e16) / QUAT_MAX), -1.0) * QUAT_SCALE);
    int _e26 = get_signed(w_2, 98u, QUAT_BITS);
    float c_3 = (max((float(_e26) / QUAT_MAX), -1.0) * QUAT_SCALE);
    float big = sqrt(max((((1.0 - (a * a)) - (b * b)) - (c_3 * c_3)), 0.0));
    if ((_e3 == 0u)) {
        q = vec4(big, a, b, c_3);
    } else {
        if ((_e3 == 1u)) {
            q = vec4(a, big, b, c_3);
        } else {
            if ((_e3 == 2u)) {
                q = vec4(a, b, big, c_3);
            } else {
                q = vec4(a, b, c_3, big);
            }
        }
    }
    vec4 _e55 = q;
    float _e57 = q.x;
    float _e59 = q.x;
    float _e62 = q.y;
    float _e64 = q.y;
    float _e68 = q.z;
    float _e70 = q.z;
    float _e74 = q.w;
    float _e76 = q.w;
    q = (_e55 / vec4(sqrt(((((_e57 * _e59) + (_e62 * _e64)) + (_e68 * _e70)) + (_e74 * _e76)))));
    float x = q.x;
    float y = q.y;
    float z = q.z;
    float qw = q.w;
    return mat3x3(vec3((1.0 - (2.0 * ((y * y) + (z * z)))), (2.0 * ((x * y) + (qw * z))), (2.0 * ((x * z) - (qw * y)))), vec3((2.0 * ((x * y) - (qw * z))), (1.0 - (2.0 * ((x * x) + (z * z)))), (2.0 * ((y * z) + (qw * x)))), vec3((2.0 * ((x * z) + (qw * y))), (2.0 * ((y * z) - (qw * x))), (1.0 - (2.0 * ((x * x) + (y * y))))));
}

vec3 decode_normal(inout uint w_3[14], mat3x3 frame, uint j) {
    uint bit_2 = (BIT_NORMAL + (18u * j));
    int _e8 = get_signed(w_3, bit_2, NORMAL_BITS);
    float u = max((float(_e8) / NORMAL_MAX), -1.0);
    int _e17 = get_signed(w_3, (bit_2 + NORMAL_BITS), NORMAL_BITS);
    float v_1 = max((float(_e17) / NORMAL_MAX), -1.0);
    float px = (0.5 * (u + v_1));
    float py = (0.5 * (u - v_1));
    float pz = ((1.0 - abs(px)) - abs(py));
    float l = sqrt((((px * px) + (py * py)) + (pz * pz)));
    vec3 local_4 = vec3((px / l), (py / l), (pz / l));
    return (((frame[0] * local_4.x) + (frame[1] * local_4.y)) + (frame[2] * local_4.z));
}

Decoded decode_vertex(inout uint w_4[14], vec3 qmin, vec3 qmax, uint vi_2) {
    Decoded out_1 = Decoded(vec3(0.0), vec3(0.0), vec3(0.0));
    vec2 xy = vec2(0.0);
    float ranges[16] = LIFT_RANGE;
    uint _e6 = get_bits(w_4, 0u, 21u);
    uint _e10 = get_bits(w_4, 21u, 21u);
    uint _e14 = get_bits(w_4, 42u, 22u);
    vec3 q_1 = vec3(float(_e6), float(_e10), float(_e14));
    vec3 centre = (qmin + ((q_1 * (qmax - qmin)) / POSITION_MAX));
    mat3x3 _e22 = decode_frame(w_4);
    vec3 _e26 = decode_normal(w_4, _e22, 0u);
    out_1.centre_normal = _e26;
    vec3 _e28 = decode_normal(w_4, _e22, vi_2);
    out_1.normal = _e28;
    out_1.position = centre;
    if ((vi_2 == 0u)) {
        Decoded _e32 = out_1;
        return _e32;
    }
    uint _e35 = get_bits(w_4, BIT_SCALE, SCALE_BITS);
    float scale = uintBitsToFloat((_e35 << SCALE_SHIFT));
    uint _e41 = get_bits(w_4, BIT_OMEGA, OMEGA_BITS);
    float w1_ = ((float(_e41) / OMEGA_MAX) * scale);
    uint _e48 = get_bits(w_4, 139u, OMEGA_BITS);
    float w2_ = ((float(_e48) / OMEGA_MAX) * scale);
    uint _e55 = get_bits(w_4, 152u, OMEGA_BITS);
    float w3_ = ((float(_e55) / OMEGA_MAX) * scale);
    uint _e62 = get_bits(w_4, 165u, OMEGA_BITS);
    float w4_ = ((float(_e62) / OMEGA_MAX) * scale);
    switch(vi_2) {
        case 1u: {
            xy = vec2(w1_, (-0.41421357 * w4_));
            break;
        }
        case 2u: {
            xy = vec2(w1_, (S * w2_));
            break;
        }
        case 3u: {
            xy = vec2((S * w1_), w2_);
            break;
        }
        case 4u: {
            xy = vec2((-0.41421357 * w3_), w2_);
            break;
        }
        case 5u: {
            xy = vec2(-(w3_), (S * w2_));
            break;
        }
        case 6u: {
            xy = vec2(-(w3_), (-0.41421357 * w4_));
            break;
        }
        case 7u: {
            xy = vec2((-0.41421357 * w3_), -(w4_));
            break;
        }
        default: {
            xy = vec2((S * w1_), -(w4_));
            break;
        }
    }
    uint _e100 = get_bits(w_4, BIT_LIFT_RANGE, LIFT_RANGE_BITS);
    float _e102 = ranges[_e100];
    float range = (_e102 * scale);
    int _e111 = get_signed(w_4, (BIT_LIFT + (LIFT_BITS * (vi_2 - 1u))), LIFT_BITS);
    float lift = (max((float(_e111) / LIFT_MAX), -1.0) * range);
    float _e120 = xy.x;
    float _e125 = xy.y;
    out_1.position = (((centre + (_e120 * _e22[0])) + (_e125 * _e22[1])) + (lift * _e22[2]));
    Decoded _e132 = out_1;
    return _e132;
}

uint[14] record_words(SplatRecord r_2) {
    return uint[14](r_2.w0_.x, r_2.w0_.y, r_2.w0_.z, r_2.w0_.w, r_2.w1_.x, r_2.w1_.y, r_2.w1_.z, r_2.w1_.w, r_2.w2_.x, r_2.w2_.y, r_2.w2_.z, r_2.w2_.w, r_2.w3_.x, r_2.w3_.y);
}

vec3 srgb_to_linear(vec3 c) {
    vec3 lo = (c / vec3(12.92));
    vec3 hi = pow(((c + vec3(0.055)) / vec3(1.055)), vec3(2.4));
    return mix(hi, lo, lessThanEqual(c, vec3(0.04045)));
}

vec3 linear_to_srgb(vec3 c_1) {
    vec3 lo_1 = (c_1 * 12.92);
    vec3 hi_1 = ((1.055 * pow(c_1, vec3(0.41666666))) - vec3(0.055));
    return mix(hi_1, lo_1, lessThanEqual(c_1, vec3(0.0031308)));
}

vec3 viridis(float t_in) {
    float t = clamp(t_in, 0.0, 1.0);
    vec3 c0_ = vec3(0.27772734, 0.0054073445, 0.3340998);
    vec3 c1_ = vec3(0.10509304, 1.4046135, 1.3845901);
    vec3 c2_ = vec3(-0.33086184, 0.21484756, 0.095095165);
    vec3 c3_ = vec3(-4.6342306, -5.799101, -19.332441);
    vec3 c4_ = vec3(6.22827, 14.179934, 56.69055);
    vec3 c5_ = vec3(4.776385, -13.745146, -65.353035);
    vec3 c6_ = vec3(-5.435456, 4.6458526, 26.312435);
    vec3 srgb = (c0_ + (t * (c1_ + (t * (c2_ + (t * (c3_ + (t * (c4_ + (t * (c5_ + (t * c6_))))))))))));
    vec3 _e49 = srgb_to_linear(clamp(srgb, vec3(0.0), vec3(1.0)));
    return _e49;
}

vec3 class_color(uint c_2) {
    vec3 lut[19] = vec3[19](vec3(0.75, 0.75, 0.75), vec3(0.6, 0.6, 0.6), vec3(0.63, 0.42, 0.22), vec3(0.55, 0.85, 0.35), vec3(0.2, 0.7, 0.2), vec3(0.05, 0.45, 0.1), vec3(0.9, 0.3, 0.2), vec3(1.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), vec3(0.15, 0.4, 0.95), vec3(0.45, 0.3, 0.45), vec3(0.3, 0.3, 0.3), vec3(1.0, 1.0, 0.0), vec3(0.95, 0.8, 0.4), vec3(1.0, 0.6, 0.0), vec3(0.8, 0.6, 0.9), vec3(0.95, 0.9, 0.6), vec3(0.5, 0.35, 0.25), vec3(0.85, 0.1, 0.55));
    if ((c_2 < 19u)) {
        vec3 _e82 = lut[c_2];
        vec3 _e83 = srgb_to_linear(_e82);
        return _e83;
    }
    vec3 _e88 = srgb_to_linear(vec3(0.3, 0.6, 0.6));
    return _e88;
}

vec4 splat_color(vec3 pos, vec3 normal, vec4 rgba_1, uint intensity_1, uint classification_1) {
    bool local_1 = false;
    bool local_2 = false;
    bool local_3 = false;
    uint m = _group_0_binding_0_vs.color_mode;
    if ((m == COLOR_MODE_RGB)) {
        uint _e14 = _group_0_binding_0_vs.attr_mask;
        local_1 = ((_e14 & ATTR_RGBA) != 0u);
    } else {
        local_1 = false;
    }
    bool _e20 = local_1;
    if (_e20) {
        return rgba_1;
    }
    if ((m == COLOR_MODE_INTENSITY)) {
        uint _e27 = _group_0_binding_0_vs.attr_mask;
        local_2 = ((_e27 & ATTR_INTENSITY) != 0u);
    } else {
        local_2 = false;
    }
    bool _e33 = local_2;
    if (_e33) {
        float _e38 = _group_0_binding_0_vs.ramp.z;
        vec3 _e40 = viridis((float(intensity_1) * _e38));
        return vec4(_e40, 1.0);
    }
    if ((m == COLOR_MODE_CLASSIFICATION)) {
        uint _e49 = _group_0_binding_0_vs.attr_mask;
        local_3 = ((_e49 & ATTR_CLASSIFICATION) != 0u);
    } else {
        local_3 = false;
    }
    bool _e55 = local_3;
    if (_e55) {
        vec3 _e56 = class_color(classification_1);
        return vec4(_e56, 1.0);
    }
    if ((m == COLOR_MODE_ELEVATION)) {
        vec4 _e63 = _group_0_binding_0_vs.up;
        float e = dot(pos, _e63.xyz);
        float _e69 = _group_0_binding_0_vs.ramp.x;
        float _e74 = _group_0_binding_0_vs.ramp.y;
        float _e78 = _group_0_binding_0_vs.ramp.x;
        vec3 _e81 = viridis(((e - _e69) / (_e74 - _e78)));
        return vec4(_e81, 1.0);
    }
    if ((m == COLOR_MODE_NORMAL)) {
        vec3 _e91 = srgb_to_linear(((normal * 0.5) + vec3(0.5)));
        return vec4(_e91, 1.0);
    }
    vec4 _e96 = _group_0_binding_0_vs.base_color;
    return _e96;
}

VertexOutput splat_common(SplatRecord r_3, uint vi_3, vec4 color, uint intensity_2, uint classification_2) {
    uint w_5[14] = uint[14](0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u);
    VertexOutput out_2 = VertexOutput(vec4(0.0), vec3(0.0), vec3(0.0), vec3(0.0), 0.0, vec4(0.0));
    uint _e5[14] = record_words(r_3);
    w_5 = _e5;
    vec4 _e9 = _group_1_binding_0_vs.quant_min;
    vec4 _e13 = _group_1_binding_0_vs.quant_max;
    Decoded _e15 = decode_vertex(w_5, _e9.xyz, _e13.xyz, vi_3);
    mat4x4 _e20 = _group_0_binding_0_vs.view_proj;
    out_2.clip = (_e20 * vec4(_e15.position, 1.0));
    out_2.world_pos = _e15.position;
    out_2.normal = _e15.normal;
    out_2.centre_normal = _e15.centre_normal;
    out_2.centre_weight = ((vi_3 == 0u) ? 1.0 : 0.0);
    vec4 _e40 = splat_color(_e15.position, _e15.normal, color, intensity_2, classification_2);
    out_2.color = _e40;
    VertexOutput _e41 = out_2;
    return _e41;
}

void main() {
    SplatRecord r = SplatRecord(_p2vs_location0, _p2vs_location1, _p2vs_location2, _p2vs_location3);
    uint vi = uint(gl_VertexID);
    vec4 _e4 = _group_0_binding_0_vs.base_color;
    VertexOutput _e7 = splat_common(r, vi, _e4, 0u, 0u);
    gl_Position = _e7.clip;
    _vs2fs_location0 = _e7.world_pos;
    _vs2fs_location1 = _e7.normal;
    _vs2fs_location2 = _e7.centre_normal;
    _vs2fs_location3 = _e7.centre_weight;
    _vs2fs_location4 = _e7.color;
    return;
}

`;var rn=`#version 300 es

precision highp float;
precision highp int;

struct Globals {
    mat4x4 view_proj;
    mat4x4 view;
    vec4 eye;
    vec4 base_color;
    uint mode;
    uint half_splats;
    uint color_mode;
    uint attr_mask;
    vec4 up;
    vec4 ramp;
};
struct Node {
    vec4 quant_min;
    vec4 quant_max;
};
struct SplatRecord {
    uvec4 w0_;
    uvec4 w1_;
    uvec4 w2_;
    uvec2 w3_;
};
struct VertexOutput {
    vec4 clip;
    vec3 world_pos;
    vec3 normal;
    vec3 centre_normal;
    float centre_weight;
    vec4 color;
};
struct Decoded {
    vec3 position;
    vec3 normal;
    vec3 centre_normal;
};
const uint SHADING_LIT = 0u;
const uint SHADING_WORLD_NORMALS = 1u;
const uint SHADING_VIEW_NORMALS = 2u;
const uint COLOR_MODE_RGB = 0u;
const uint COLOR_MODE_INTENSITY = 1u;
const uint COLOR_MODE_CLASSIFICATION = 2u;
const uint COLOR_MODE_ELEVATION = 3u;
const uint COLOR_MODE_NORMAL = 4u;
const uint COLOR_MODE_NONE = 5u;
const uint ATTR_RGBA = 1u;
const uint ATTR_INTENSITY = 2u;
const uint ATTR_CLASSIFICATION = 4u;
const uint RECORD_WORDS = 14u;
const uint BIT_POSITION[3] = uint[3](0u, 21u, 42u);
const uint POSITION_BITS[3] = uint[3](21u, 21u, 22u);
const vec3 POSITION_MAX = vec3(2097151.0, 2097151.0, 4194303.0);
const uint BIT_QUAT_IDX = 64u;
const uint QUAT_IDX_BITS = 2u;
const uint BIT_QUAT = 66u;
const uint QUAT_BITS = 16u;
const float QUAT_MAX = 32767.0;
const float QUAT_SCALE = 0.70710677;
const uint BIT_SCALE = 114u;
const uint SCALE_BITS = 12u;
const uint SCALE_SHIFT = 19u;
const uint BIT_OMEGA = 126u;
const uint OMEGA_BITS = 13u;
const float OMEGA_MAX = 8191.0;
const uint BIT_LIFT_RANGE = 178u;
const uint LIFT_RANGE_BITS = 4u;
const uint BIT_LIFT = 182u;
const uint LIFT_BITS = 13u;
const float LIFT_MAX = 4095.0;
const uint BIT_NORMAL = 286u;
const uint NORMAL_BITS = 9u;
const float NORMAL_MAX = 255.0;
const float LIFT_RANGE[16] = float[16](2.0, 1.5874012, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026, 0.31498027, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625);
const float S = 0.41421357;

layout(std140) uniform Globals_block_0Vertex { Globals _group_0_binding_0_vs; };

layout(std140) uniform Node_block_1Vertex { Node _group_1_binding_0_vs; };

layout(location = 0) in uvec4 _p2vs_location0;
layout(location = 1) in uvec4 _p2vs_location1;
layout(location = 2) in uvec4 _p2vs_location2;
layout(location = 3) in uvec2 _p2vs_location3;
layout(location = 4) in vec4 _p2vs_location4;
layout(location = 5) in uint _p2vs_location5;
layout(location = 6) in uint _p2vs_location6;
smooth out vec3 _vs2fs_location0;
smooth out vec3 _vs2fs_location1;
flat out vec3 _vs2fs_location2;
smooth out float _vs2fs_location3;
smooth out vec4 _vs2fs_location4;

uint get_bits(inout uint w[14], uint bit, uint width) {
    uint v = 0u;
    bool local = false;
    uint i = (bit >> 5u);
    uint s = (bit & 31u);
    uint _e8 = w[i];
    v = (_e8 >> s);
    if ((s != 0u)) {
        local = ((s + width) > 32u);
    } else {
        local = false;
    }
    bool _e19 = local;
    if (_e19) {
        uint _e20 = v;
        uint _e24 = w[(i + 1u)];
        v = (_e20 | (_e24 << (32u - s)));
    }
    if ((width == 32u)) {
        uint _e31 = v;
        return _e31;
    }
    uint _e32 = v;
    return (_e32 & ((1u << width) - 1u));
}

int get_signed(inout uint w_1[14], uint bit_1, uint width_1) {
    uint _e3 = get_bits(w_1, bit_1, width_1);
    return (int((_e3 << (32u - width_1))) >> (32u - width_1));
}

mat3x3 decode_frame(inout uint w_2[14]) {
    vec4 q = vec4(0.0);
    uint _e3 = get_bits(w_2, BIT_QUAT_IDX, QUAT_IDX_BITS);
    int _e6 = get_signed(w_2, BIT_QUAT, QUAT_BITS);
    float a = (max((float(_e6) / QUAT_MAX), -1.0) * QUAT_SCALE);
    int _e16 = get_signed(w_2, 82u, QUAT_BITS);
    float b = (max((float(_e16) / QUAT_MAX), -1.0) * QUAT_SCALE);
    int _e26 = get_signed(w_2, 98u, QUAT_BITS);
    float c_3 = (max((float(_e26) / QUAT_MAX), -1.0) * QUAT_SCALE);
    float big = sqrt(max((((1.0 - (a * a)) - (b * b)) - (c_3 * c_3)), 0.0));
    if ((_e3 == 0u)) {
        q = vec4(big, a, b, c_3);
    } else {
        if ((_e3 == 1u)) {
            q = vec4(a, big, b, c_3);
        } else {
            if ((_e3 == 2u)) {
                q = vec4(a, b, big, c_3);
            } else {
                q = vec4(a, b, c_3, big);
            }
        }
    }
    vec4 _e55 = q;
    float _e57 = q.x;
    float _e59 = q.x;
    float _e62 = q.y;
    float _e64 = q.y;
    float _e68 = q.z;
    float _e70 = q.z;
    float _e74 = q.w;
    float _e76 = q.w;
    q = (_e55 / vec4(sqrt(((((_e57 * _e59) + (_e62 * _e64)) + (_e68 * _e70)) + (_e74 * _e76)))));
    float x = q.x;
    float y = q.y;
    float z = q.z;
    float qw = q.w;
    return mat3x3(vec3((1.0 - (2.0 * ((y * y) + (z * z)))), (2.0 * ((x * y) + (qw * z))), (2.0 * ((x * z) - (qw * y)))), vec3((2.0 * ((x * y) - (qw * z))), (1.0 - (2.0 * ((x * x) + (z * z)))), (2.0 * ((y * z) + (qw * x)))), vec3((2.0 * ((x * z) + (qw * y))), (2.0 * ((y * z) - (qw * x))), (1.0 - (2.0 * ((x * x) + (y * y))))));
}

vec3 decode_normal(inout uint w_3[14], mat3x3 frame, uint j) {
    uint bit_2 = (BIT_NORMAL + (18u * j));
    int _e8 = get_signed(w_3, bit_2, NORMAL_BITS);
    float u = max((float(_e8) / NORMAL_MAX), -1.0);
    int _e17 = get_signed(w_3, (bit_2 + NORMAL_BITS), NORMAL_BITS);
    float v_1 = max((float(_e17) / NORMAL_MAX), -1.0);
    float px = (0.5 * (u + v_1));
    float py = (0.5 * (u - v_1));
    float pz = ((1.0 - abs(px)) - abs(py));
    float l = sqrt((((px * px) + (py * py)) + (pz * pz)));
    vec3 local_4 = vec3((px / l), (py / l), (pz / l));
    return (((frame[0] * local_4.x) + (frame[1] * local_4.y)) + (frame[2] * local_4.z));
}

Decoded decode_vertex(inout uint w_4[14], vec3 qmin, vec3 qmax, uint vi_2) {
    Decoded out_1 = Decoded(vec3(0.0), vec3(0.0), vec3(0.0));
    vec2 xy = vec2(0.0);
    float ranges[16] = LIFT_RANGE;
    uint _e6 = get_bits(w_4, 0u, 21u);
    uint _e10 = get_bits(w_4, 21u, 21u);
    uint _e14 = get_bits(w_4, 42u, 22u);
    vec3 q_1 = vec3(float(_e6), float(_e10), float(_e14));
    vec3 centre = (qmin + ((q_1 * (qmax - qmin)) / POSITION_MAX));
    mat3x3 _e22 = decode_frame(w_4);
    vec3 _e26 = decode_normal(w_4, _e22, 0u);
    out_1.centre_normal = _e26;
    vec3 _e28 = decode_normal(w_4, _e22, vi_2);
    out_1.normal = _e28;
    out_1.position = centre;
    if ((vi_2 == 0u)) {
        Decoded _e32 = out_1;
        return _e32;
    }
    uint _e35 = get_bits(w_4, BIT_SCALE, SCALE_BITS);
    float scale = uintBitsToFloat((_e35 << SCALE_SHIFT));
    uint _e41 = get_bits(w_4, BIT_OMEGA, OMEGA_BITS);
    float w1_ = ((float(_e41) / OMEGA_MAX) * scale);
    uint _e48 = get_bits(w_4, 139u, OMEGA_BITS);
    float w2_ = ((float(_e48) / OMEGA_MAX) * scale);
    uint _e55 = get_bits(w_4, 152u, OMEGA_BITS);
    float w3_ = ((float(_e55) / OMEGA_MAX) * scale);
    uint _e62 = get_bits(w_4, 165u, OMEGA_BITS);
    float w4_ = ((float(_e62) / OMEGA_MAX) * scale);
    switch(vi_2) {
        case 1u: {
            xy = vec2(w1_, (-0.41421357 * w4_));
            break;
        }
        case 2u: {
            xy = vec2(w1_, (S * w2_));
            break;
        }
        case 3u: {
            xy = vec2((S * w1_), w2_);
            break;
        }
        case 4u: {
            xy = vec2((-0.41421357 * w3_), w2_);
            break;
        }
        case 5u: {
            xy = vec2(-(w3_), (S * w2_));
            break;
        }
        case 6u: {
            xy = vec2(-(w3_), (-0.41421357 * w4_));
            break;
        }
        case 7u: {
            xy = vec2((-0.41421357 * w3_), -(w4_));
            break;
        }
        default: {
            xy = vec2((S * w1_), -(w4_));
            break;
        }
    }
    uint _e100 = get_bits(w_4, BIT_LIFT_RANGE, LIFT_RANGE_BITS);
    float _e102 = ranges[_e100];
    float range = (_e102 * scale);
    int _e111 = get_signed(w_4, (BIT_LIFT + (LIFT_BITS * (vi_2 - 1u))), LIFT_BITS);
    float lift = (max((float(_e111) / LIFT_MAX), -1.0) * range);
    float _e120 = xy.x;
    float _e125 = xy.y;
    out_1.position = (((centre + (_e120 * _e22[0])) + (_e125 * _e22[1])) + (lift * _e22[2]));
    Decoded _e132 = out_1;
    return _e132;
}

uint[14] record_words(SplatRecord r_2) {
    return uint[14](r_2.w0_.x, r_2.w0_.y, r_2.w0_.z, r_2.w0_.w, r_2.w1_.x, r_2.w1_.y, r_2.w1_.z, r_2.w1_.w, r_2.w2_.x, r_2.w2_.y, r_2.w2_.z, r_2.w2_.w, r_2.w3_.x, r_2.w3_.y);
}

vec3 srgb_to_linear(vec3 c) {
    vec3 lo = (c / vec3(12.92));
    vec3 hi = pow(((c + vec3(0.055)) / vec3(1.055)), vec3(2.4));
    return mix(hi, lo, lessThanEqual(c, vec3(0.04045)));
}

vec3 linear_to_srgb(vec3 c_1) {
    vec3 lo_1 = (c_1 * 12.92);
    vec3 hi_1 = ((1.055 * pow(c_1, vec3(0.41666666))) - vec3(0.055));
    return mix(hi_1, lo_1, lessThanEqual(c_1, vec3(0.0031308)));
}

vec3 viridis(float t_in) {
    float t = clamp(t_in, 0.0, 1.0);
    vec3 c0_ = vec3(0.27772734, 0.0054073445, 0.3340998);
    vec3 c1_ = vec3(0.10509304, 1.4046135, 1.3845901);
    vec3 c2_ = vec3(-0.33086184, 0.21484756, 0.095095165);
    vec3 c3_ = vec3(-4.6342306, -5.799101, -19.332441);
    vec3 c4_ = vec3(6.22827, 14.179934, 56.69055);
    vec3 c5_ = vec3(4.776385, -13.745146, -65.353035);
    vec3 c6_ = vec3(-5.435456, 4.6458526, 26.312435);
    vec3 srgb = (c0_ + (t * (c1_ + (t * (c2_ + (t * (c3_ + (t * (c4_ + (t * (c5_ + (t * c6_))))))))))));
    vec3 _e49 = srgb_to_linear(clamp(srgb, vec3(0.0), vec3(1.0)));
    return _e49;
}

vec3 class_color(uint c_2) {
    vec3 lut[19] = vec3[19](vec3(0.75, 0.75, 0.75), vec3(0.6, 0.6, 0.6), vec3(0.63, 0.42, 0.22), vec3(0.55, 0.85, 0.35), vec3(0.2, 0.7, 0.2), vec3(0.05, 0.45, 0.1), vec3(0.9, 0.3, 0.2), vec3(1.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), vec3(0.15, 0.4, 0.95), vec3(0.45, 0.3, 0.45), vec3(0.3, 0.3, 0.3), vec3(1.0, 1.0, 0.0), vec3(0.95, 0.8, 0.4), vec3(1.0, 0.6, 0.0), vec3(0.8, 0.6, 0.9), vec3(0.95, 0.9, 0.6), vec3(0.5, 0.35, 0.25), vec3(0.85, 0.1, 0.55));
    if ((c_2 < 19u)) {
        vec3 _e82 = lut[c_2];
        vec3 _e83 = srgb_to_linear(_e82);
        return _e83;
    }
    vec3 _e88 = srgb_to_linear(vec3(0.3, 0.6, 0.6));
    return _e88;
}

vec4 splat_color(vec3 pos, vec3 normal, vec4 rgba_1, uint intensity_1, uint classification_1) {
    bool local_1 = false;
    bool local_2 = false;
    bool local_3 = false;
    uint m = _group_0_binding_0_vs.color_mode;
    if ((m == COLOR_MODE_RGB)) {
        uint _e14 = _group_0_binding_0_vs.attr_mask;
        local_1 = ((_e14 & ATTR_RGBA) != 0u);
    } else {
        local_1 = false;
    }
    bool _e20 = local_1;
    if (_e20) {
        return rgba_1;
    }
    if ((m == COLOR_MODE_INTENSITY)) {
        uint _e27 = _group_0_binding_0_vs.attr_mask;
        local_2 = ((_e27 & ATTR_INTENSITY) != 0u);
    } else {
        local_2 = false;
    }
    bool _e33 = local_2;
    if (_e33) {
        float _e38 = _group_0_binding_0_vs.ramp.z;
        vec3 _e40 = viridis((float(intensity_1) * _e38));
        return vec4(_e40, 1.0);
    }
    if ((m == COLOR_MODE_CLASSIFICATION)) {
        uint _e49 = _group_0_binding_0_vs.attr_mask;
        local_3 = ((_e49 & ATTR_CLASSIFICATION) != 0u);
    } else {
        local_3 = false;
    }
    bool _e55 = local_3;
    if (_e55) {
        vec3 _e56 = class_color(classification_1);
        return vec4(_e56, 1.0);
    }
    if ((m == COLOR_MODE_ELEVATION)) {
        vec4 _e63 = _group_0_binding_0_vs.up;
        float e = dot(pos, _e63.xyz);
        float _e69 = _group_0_binding_0_vs.ramp.x;
        float _e74 = _group_0_binding_0_vs.ramp.y;
        float _e78 = _group_0_binding_0_vs.ramp.x;
        vec3 _e81 = viridis(((e - _e69) / (_e74 - _e78)));
        return vec4(_e81, 1.0);
    }
    if ((m == COLOR_MODE_NORMAL)) {
        vec3 _e91 = srgb_to_linear(((normal * 0.5) + vec3(0.5)));
        return vec4(_e91, 1.0);
    }
    vec4 _e96 = _group_0_binding_0_vs.base_color;
    return _e96;
}

VertexOutput splat_common(SplatRecord r_3, uint vi_3, vec4 color, uint intensity_2, uint classification_2) {
    uint w_5[14] = uint[14](0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u);
    VertexOutput out_2 = VertexOutput(vec4(0.0), vec3(0.0), vec3(0.0), vec3(0.0), 0.0, vec4(0.0));
    uint _e5[14] = record_words(r_3);
    w_5 = _e5;
    vec4 _e9 = _group_1_binding_0_vs.quant_min;
    vec4 _e13 = _group_1_binding_0_vs.quant_max;
    Decoded _e15 = decode_vertex(w_5, _e9.xyz, _e13.xyz, vi_3);
    mat4x4 _e20 = _group_0_binding_0_vs.view_proj;
    out_2.clip = (_e20 * vec4(_e15.position, 1.0));
    out_2.world_pos = _e15.position;
    out_2.normal = _e15.normal;
    out_2.centre_normal = _e15.centre_normal;
    out_2.centre_weight = ((vi_3 == 0u) ? 1.0 : 0.0);
    vec4 _e40 = splat_color(_e15.position, _e15.normal, color, intensity_2, classification_2);
    out_2.color = _e40;
    VertexOutput _e41 = out_2;
    return _e41;
}

void main() {
    SplatRecord r_1 = SplatRecord(_p2vs_location0, _p2vs_location1, _p2vs_location2, _p2vs_location3);
    vec4 rgba = _p2vs_location4;
    uint intensity = _p2vs_location5;
    uint classification = _p2vs_location6;
    uint vi_1 = uint(gl_VertexID);
    vec3 _e6 = srgb_to_linear(rgba.xyz);
    VertexOutput _e9 = splat_common(r_1, vi_1, vec4(_e6, rgba.w), intensity, classification);
    gl_Position = _e9.clip;
    _vs2fs_location0 = _e9.world_pos;
    _vs2fs_location1 = _e9.normal;
    _vs2fs_location2 = _e9.centre_normal;
    _vs2fs_location3 = _e9.centre_weight;
    _vs2fs_location4 = _e9.color;
    return;
}

`;var on=`#version 300 es

precision highp float;
precision highp int;

struct Globals {
    mat4x4 view_proj;
    mat4x4 view;
    vec4 eye;
    vec4 base_color;
    uint mode;
    uint half_splats;
    uint color_mode;
    uint attr_mask;
    vec4 up;
    vec4 ramp;
};
struct Node {
    vec4 quant_min;
    vec4 quant_max;
};
struct SplatRecord {
    uvec4 w0_;
    uvec4 w1_;
    uvec4 w2_;
    uvec2 w3_;
};
struct VertexOutput {
    vec4 clip;
    vec3 world_pos;
    vec3 normal;
    vec3 centre_normal;
    float centre_weight;
    vec4 color;
};
struct Decoded {
    vec3 position;
    vec3 normal;
    vec3 centre_normal;
};
const uint SHADING_LIT = 0u;
const uint SHADING_WORLD_NORMALS = 1u;
const uint SHADING_VIEW_NORMALS = 2u;
const uint COLOR_MODE_RGB = 0u;
const uint COLOR_MODE_INTENSITY = 1u;
const uint COLOR_MODE_CLASSIFICATION = 2u;
const uint COLOR_MODE_ELEVATION = 3u;
const uint COLOR_MODE_NORMAL = 4u;
const uint COLOR_MODE_NONE = 5u;
const uint ATTR_RGBA = 1u;
const uint ATTR_INTENSITY = 2u;
const uint ATTR_CLASSIFICATION = 4u;
const uint RECORD_WORDS = 14u;
const uint BIT_POSITION[3] = uint[3](0u, 21u, 42u);
const uint POSITION_BITS[3] = uint[3](21u, 21u, 22u);
const vec3 POSITION_MAX = vec3(2097151.0, 2097151.0, 4194303.0);
const uint BIT_QUAT_IDX = 64u;
const uint QUAT_IDX_BITS = 2u;
const uint BIT_QUAT = 66u;
const uint QUAT_BITS = 16u;
const float QUAT_MAX = 32767.0;
const float QUAT_SCALE = 0.70710677;
const uint BIT_SCALE = 114u;
const uint SCALE_BITS = 12u;
const uint SCALE_SHIFT = 19u;
const uint BIT_OMEGA = 126u;
const uint OMEGA_BITS = 13u;
const float OMEGA_MAX = 8191.0;
const uint BIT_LIFT_RANGE = 178u;
const uint LIFT_RANGE_BITS = 4u;
const uint BIT_LIFT = 182u;
const uint LIFT_BITS = 13u;
const float LIFT_MAX = 4095.0;
const uint BIT_NORMAL = 286u;
const uint NORMAL_BITS = 9u;
const float NORMAL_MAX = 255.0;
const float LIFT_RANGE[16] = float[16](2.0, 1.5874012, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026, 0.31498027, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625);
const float S = 0.41421357;

layout(std140) uniform Globals_block_0Fragment { Globals _group_0_binding_0_fs; };

smooth in vec3 _vs2fs_location0;
smooth in vec3 _vs2fs_location1;
flat in vec3 _vs2fs_location2;
smooth in float _vs2fs_location3;
smooth in vec4 _vs2fs_location4;
layout(location = 0) out vec4 _fs2p_location0;

uint get_bits(inout uint w[14], uint bit, uint width) {
    uint v = 0u;
    bool local = false;
    uint i = (bit >> 5u);
    uint s = (bit & 31u);
    uint _e8 = w[i];
    v = (_e8 >> s);
    if ((s != 0u)) {
        local = ((s + width) > 32u);
    } else {
        local = false;
    }
    bool _e19 = local;
    if (_e19) {
        uint _e20 = v;
        uint _e24 = w[(i + 1u)];
        v = (_e20 | (_e24 << (32u - s)));
    }
    if ((width == 32u)) {
        uint _e31 = v;
        return _e31;
    }
    uint _e32 = v;
    return (_e32 & ((1u << width) - 1u));
}

int get_signed(inout uint w_1[14], uint bit_1, uint width_1) {
    uint _e3 = get_bits(w_1, bit_1, width_1);
    return (int((_e3 << (32u - width_1))) >> (32u - width_1));
}

mat3x3 decode_frame(inout uint w_2[14]) {
    vec4 q = vec4(0.0);
    uint _e3 = get_bits(w_2, BIT_QUAT_IDX, QUAT_IDX_BITS);
    int _e6 = get_signed(w_2, BIT_QUAT, QUAT_BITS);
    float a = (max((float(_e6) / QUAT_MAX), -1.0) * QUAT_SCALE);
    int _e16 = get_signed(w_2, 82u, QUAT_BITS);
    float b = (max((float(_e16) / QUAT_MAX), -1.0) * QUAT_SCALE);
    int _e26 = get_signed(w_2, 98u, QUAT_BITS);
    float c_3 = (max((float(_e26) / QUAT_MAX), -1.0) * QUAT_SCALE);
    float big = sqrt(max((((1.0 - (a * a)) - (b * b)) - (c_3 * c_3)), 0.0));
    if ((_e3 == 0u)) {
        q = vec4(big, a, b, c_3);
    } else {
        if ((_e3 == 1u)) {
            q = vec4(a, big, b, c_3);
        } else {
            if ((_e3 == 2u)) {
                q = vec4(a, b, big, c_3);
            } else {
                q = vec4(a, b, c_3, big);
            }
        }
    }
    vec4 _e55 = q;
    float _e57 = q.x;
    float _e59 = q.x;
    float _e62 = q.y;
    float _e64 = q.y;
    float _e68 = q.z;
    float _e70 = q.z;
    float _e74 = q.w;
    float _e76 = q.w;
    q = (_e55 / vec4(sqrt(((((_e57 * _e59) + (_e62 * _e64)) + (_e68 * _e70)) + (_e74 * _e76)))));
    float x = q.x;
    float y = q.y;
    float z = q.z;
    float qw = q.w;
    return mat3x3(vec3((1.0 - (2.0 * ((y * y) + (z * z)))), (2.0 * ((x * y) + (qw * z))), (2.0 * ((x * z) - (qw * y)))), vec3((2.0 * ((x * y) - (qw * z))), (1.0 - (2.0 * ((x * x) + (z * z)))), (2.0 * ((y * z) + (qw * x)))), vec3((2.0 * ((x * z) + (qw * y))), (2.0 * ((y * z) - (qw * x))), (1.0 - (2.0 * ((x * x) + (y * y))))));
}

vec3 decode_normal(inout uint w_3[14], mat3x3 frame, uint j) {
    uint bit_2 = (BIT_NORMAL + (18u * j));
    int _e8 = get_signed(w_3, bit_2, NORMAL_BITS);
    float u = max((float(_e8) / NORMAL_MAX), -1.0);
    int _e17 = get_signed(w_3, (bit_2 + NORMAL_BITS), NORMAL_BITS);
    float v_1 = max((float(_e17) / NORMAL_MAX), -1.0);
    float px = (0.5 * (u + v_1));
    float py = (0.5 * (u - v_1));
    float pz = ((1.0 - abs(px)) - abs(py));
    float l = sqrt((((px * px) + (py * py)) + (pz * pz)));
    vec3 local_4 = vec3((px / l), (py / l), (pz / l));
    return (((frame[0] * local_4.x) + (frame[1] * local_4.y)) + (frame[2] * local_4.z));
}

Decoded decode_vertex(inout uint w_4[14], vec3 qmin, vec3 qmax, uint vi_2) {
    Decoded out_1 = Decoded(vec3(0.0), vec3(0.0), vec3(0.0));
    vec2 xy = vec2(0.0);
    float ranges[16] = LIFT_RANGE;
    uint _e6 = get_bits(w_4, 0u, 21u);
    uint _e10 = get_bits(w_4, 21u, 21u);
    uint _e14 = get_bits(w_4, 42u, 22u);
    vec3 q_1 = vec3(float(_e6), float(_e10), float(_e14));
    vec3 centre = (qmin + ((q_1 * (qmax - qmin)) / POSITION_MAX));
    mat3x3 _e22 = decode_frame(w_4);
    vec3 _e26 = decode_normal(w_4, _e22, 0u);
    out_1.centre_normal = _e26;
    vec3 _e28 = decode_normal(w_4, _e22, vi_2);
    out_1.normal = _e28;
    out_1.position = centre;
    if ((vi_2 == 0u)) {
        Decoded _e32 = out_1;
        return _e32;
    }
    uint _e35 = get_bits(w_4, BIT_SCALE, SCALE_BITS);
    float scale = uintBitsToFloat((_e35 << SCALE_SHIFT));
    uint _e41 = get_bits(w_4, BIT_OMEGA, OMEGA_BITS);
    float w1_ = ((float(_e41) / OMEGA_MAX) * scale);
    uint _e48 = get_bits(w_4, 139u, OMEGA_BITS);
    float w2_ = ((float(_e48) / OMEGA_MAX) * scale);
    uint _e55 = get_bits(w_4, 152u, OMEGA_BITS);
    float w3_ = ((float(_e55) / OMEGA_MAX) * scale);
    uint _e62 = get_bits(w_4, 165u, OMEGA_BITS);
    float w4_ = ((float(_e62) / OMEGA_MAX) * scale);
    switch(vi_2) {
        case 1u: {
            xy = vec2(w1_, (-0.41421357 * w4_));
            break;
        }
        case 2u: {
            xy = vec2(w1_, (S * w2_));
            break;
        }
        case 3u: {
            xy = vec2((S * w1_), w2_);
            break;
        }
        case 4u: {
            xy = vec2((-0.41421357 * w3_), w2_);
            break;
        }
        case 5u: {
            xy = vec2(-(w3_), (S * w2_));
            break;
        }
        case 6u: {
            xy = vec2(-(w3_), (-0.41421357 * w4_));
            break;
        }
        case 7u: {
            xy = vec2((-0.41421357 * w3_), -(w4_));
            break;
        }
        default: {
            xy = vec2((S * w1_), -(w4_));
            break;
        }
    }
    uint _e100 = get_bits(w_4, BIT_LIFT_RANGE, LIFT_RANGE_BITS);
    float _e102 = ranges[_e100];
    float range = (_e102 * scale);
    int _e111 = get_signed(w_4, (BIT_LIFT + (LIFT_BITS * (vi_2 - 1u))), LIFT_BITS);
    float lift = (max((float(_e111) / LIFT_MAX), -1.0) * range);
    float _e120 = xy.x;
    float _e125 = xy.y;
    out_1.position = (((centre + (_e120 * _e22[0])) + (_e125 * _e22[1])) + (lift * _e22[2]));
    Decoded _e132 = out_1;
    return _e132;
}

uint[14] record_words(SplatRecord r_2) {
    return uint[14](r_2.w0_.x, r_2.w0_.y, r_2.w0_.z, r_2.w0_.w, r_2.w1_.x, r_2.w1_.y, r_2.w1_.z, r_2.w1_.w, r_2.w2_.x, r_2.w2_.y, r_2.w2_.z, r_2.w2_.w, r_2.w3_.x, r_2.w3_.y);
}

vec3 srgb_to_linear(vec3 c) {
    vec3 lo = (c / vec3(12.92));
    vec3 hi = pow(((c + vec3(0.055)) / vec3(1.055)), vec3(2.4));
    return mix(hi, lo, lessThanEqual(c, vec3(0.04045)));
}

vec3 linear_to_srgb(vec3 c_1) {
    vec3 lo_1 = (c_1 * 12.92);
    vec3 hi_1 = ((1.055 * pow(c_1, vec3(0.41666666))) - vec3(0.055));
    return mix(hi_1, lo_1, lessThanEqual(c_1, vec3(0.0031308)));
}

vec3 viridis(float t_in) {
    float t = clamp(t_in, 0.0, 1.0);
    vec3 c0_ = vec3(0.27772734, 0.0054073445, 0.3340998);
    vec3 c1_ = vec3(0.10509304, 1.4046135, 1.3845901);
    vec3 c2_ = vec3(-0.33086184, 0.21484756, 0.095095165);
    vec3 c3_ = vec3(-4.6342306, -5.799101, -19.332441);
    vec3 c4_ = vec3(6.22827, 14.179934, 56.69055);
    vec3 c5_ = vec3(4.776385, -13.745146, -65.353035);
    vec3 c6_ = vec3(-5.435456, 4.6458526, 26.312435);
    vec3 srgb = (c0_ + (t * (c1_ + (t * (c2_ + (t * (c3_ + (t * (c4_ + (t * (c5_ + (t * c6_))))))))))));
    vec3 _e49 = srgb_to_linear(clamp(srgb, vec3(0.0), vec3(1.0)));
    return _e49;
}

vec3 class_color(uint c_2) {
    vec3 lut[19] = vec3[19](vec3(0.75, 0.75, 0.75), vec3(0.6, 0.6, 0.6), vec3(0.63, 0.42, 0.22), vec3(0.55, 0.85, 0.35), vec3(0.2, 0.7, 0.2), vec3(0.05, 0.45, 0.1), vec3(0.9, 0.3, 0.2), vec3(1.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), vec3(0.15, 0.4, 0.95), vec3(0.45, 0.3, 0.45), vec3(0.3, 0.3, 0.3), vec3(1.0, 1.0, 0.0), vec3(0.95, 0.8, 0.4), vec3(1.0, 0.6, 0.0), vec3(0.8, 0.6, 0.9), vec3(0.95, 0.9, 0.6), vec3(0.5, 0.35, 0.25), vec3(0.85, 0.1, 0.55));
    if ((c_2 < 19u)) {
        vec3 _e82 = lut[c_2];
        vec3 _e83 = srgb_to_linear(_e82);
        return _e83;
    }
    vec3 _e88 = srgb_to_linear(vec3(0.3, 0.6, 0.6));
    return _e88;
}

vec4 splat_color(vec3 pos, vec3 normal, vec4 rgba_1, uint intensity_1, uint classification_1) {
    bool local_1 = false;
    bool local_2 = false;
    bool local_3 = false;
    uint m = _group_0_binding_0_fs.color_mode;
    if ((m == COLOR_MODE_RGB)) {
        uint _e14 = _group_0_binding_0_fs.attr_mask;
        local_1 = ((_e14 & ATTR_RGBA) != 0u);
    } else {
        local_1 = false;
    }
    bool _e20 = local_1;
    if (_e20) {
        return rgba_1;
    }
    if ((m == COLOR_MODE_INTENSITY)) {
        uint _e27 = _group_0_binding_0_fs.attr_mask;
        local_2 = ((_e27 & ATTR_INTENSITY) != 0u);
    } else {
        local_2 = false;
    }
    bool _e33 = local_2;
    if (_e33) {
        float _e38 = _group_0_binding_0_fs.ramp.z;
        vec3 _e40 = viridis((float(intensity_1) * _e38));
        return vec4(_e40, 1.0);
    }
    if ((m == COLOR_MODE_CLASSIFICATION)) {
        uint _e49 = _group_0_binding_0_fs.attr_mask;
        local_3 = ((_e49 & ATTR_CLASSIFICATION) != 0u);
    } else {
        local_3 = false;
    }
    bool _e55 = local_3;
    if (_e55) {
        vec3 _e56 = class_color(classification_1);
        return vec4(_e56, 1.0);
    }
    if ((m == COLOR_MODE_ELEVATION)) {
        vec4 _e63 = _group_0_binding_0_fs.up;
        float e = dot(pos, _e63.xyz);
        float _e69 = _group_0_binding_0_fs.ramp.x;
        float _e74 = _group_0_binding_0_fs.ramp.y;
        float _e78 = _group_0_binding_0_fs.ramp.x;
        vec3 _e81 = viridis(((e - _e69) / (_e74 - _e78)));
        return vec4(_e81, 1.0);
    }
    if ((m == COLOR_MODE_NORMAL)) {
        vec3 _e91 = srgb_to_linear(((normal * 0.5) + vec3(0.5)));
        return vec4(_e91, 1.0);
    }
    vec4 _e96 = _group_0_binding_0_fs.base_color;
    return _e96;
}

void main() {
    VertexOutput in_ = VertexOutput(gl_FragCoord, _vs2fs_location0, _vs2fs_location1, _vs2fs_location2, _vs2fs_location3, _vs2fs_location4);
    vec3 n_raw = vec3(0.0);
    vec3 n_1 = vec3(0.0);
    n_raw = in_.normal;
    uint _e5 = _group_0_binding_0_fs.half_splats;
    if ((_e5 != 0u)) {
        if ((in_.centre_weight < 0.5)) {
            discard;
        }
        n_raw = ((2.0 * in_.normal) - in_.centre_normal);
    }
    vec3 _e16 = n_raw;
    n_1 = normalize(_e16);
    vec4 _e21 = _group_0_binding_0_fs.eye;
    vec3 v_2 = normalize((_e21.xyz - in_.world_pos));
    vec3 _e26 = n_1;
    if ((dot(_e26, v_2) < 0.0)) {
        vec3 _e30 = n_1;
        n_1 = -(_e30);
    }
    uint _e34 = _group_0_binding_0_fs.mode;
    if ((_e34 == SHADING_WORLD_NORMALS)) {
        vec3 _e37 = n_1;
        _fs2p_location0 = vec4(((_e37 * 0.5) + vec3(0.5)), 1.0);
        return;
    }
    uint _e47 = _group_0_binding_0_fs.mode;
    if ((_e47 == SHADING_VIEW_NORMALS)) {
        mat4x4 _e52 = _group_0_binding_0_fs.view;
        vec3 _e53 = n_1;
        vec3 nv = normalize((_e52 * vec4(_e53, 0.0)).xyz);
        _fs2p_location0 = vec4(((nv * 0.5) + vec3(0.5)), 1.0);
        return;
    }
    vec3 _e66 = n_1;
    float ndv = max(dot(_e66, v_2), 0.0);
    float diffuse = (0.15 + (0.85 * ndv));
    float specular = (0.25 * pow(ndv, 40.0));
    vec3 lit = ((in_.color.xyz * diffuse) + vec3(specular));
    vec3 _e88 = linear_to_srgb(clamp(lit, vec3(0.0), vec3(1.0)));
    _fs2p_location0 = vec4(_e88, 1.0);
    return;
}

`;function $n(n){let e=new Float32Array(n);for(let r=0;r<4;r++)e[4*r+2]=2*n[4*r+2]-n[4*r+3];return e}var $e=class n{info;gl;programs;globals;indices;fbo=null;samples;constructor(e,r){this.gl=e,this.info=r,this.samples=Math.min(_e,e.getParameter(e.MAX_SAMPLES)),this.programs=[this.program(nn),this.program(rn)],this.globals=e.createBuffer(),e.bindBuffer(e.UNIFORM_BUFFER,this.globals),e.bufferData(e.UNIFORM_BUFFER,ye,e.DYNAMIC_DRAW),this.indices=e.createBuffer(),e.bindBuffer(e.ELEMENT_ARRAY_BUFFER,this.indices),e.bufferData(e.ELEMENT_ARRAY_BUFFER,we,e.STATIC_DRAW)}static create(e){let r=e.getContext("webgl2",{antialias:!1,depth:!1,alpha:!1,preserveDrawingBuffer:!0});if(!r)return"this browser has no WebGL2";let t=r.getExtension("WEBGL_debug_renderer_info"),o=String(r.getParameter(t?t.UNMASKED_RENDERER_WEBGL:r.RENDERER)),a={kind:"webgl2",vendor:String(r.getParameter(t?t.UNMASKED_VENDOR_WEBGL:r.VENDOR)),architecture:"",description:o,isFallbackAdapter:/swiftshader|llvmpipe|software/i.test(o)};try{return new n(r,a)}catch(c){return String(c instanceof Error?c.message:c)}}program(e){let r=this.gl,t=(a,c)=>{let u=r.createShader(a);if(r.shaderSource(u,c),r.compileShader(u),!r.getShaderParameter(u,r.COMPILE_STATUS))throw new Error(`GLSL compile failed: ${r.getShaderInfoLog(u)}`);return u},o=r.createProgram();if(r.attachShader(o,t(r.VERTEX_SHADER,e)),r.attachShader(o,t(r.FRAGMENT_SHADER,on)),r.linkProgram(o),!r.getProgramParameter(o,r.LINK_STATUS))throw new Error(`GLSL link failed: ${r.getProgramInfoLog(o)}`);let s=(a,c)=>{let u=r.getUniformBlockIndex(o,a);u!==r.INVALID_INDEX&&r.uniformBlockBinding(o,u,c)};return s("Globals_block_0Vertex",0),s("Globals_block_0Fragment",0),s("Node_block_1Vertex",1),o}upload(e){let{records:r,attrs:t}=e,o=this.gl,s=o.createVertexArray();o.bindVertexArray(s);let a=o.createBuffer();o.bindBuffer(o.ARRAY_BUFFER,a),o.bufferData(o.ARRAY_BUFFER,r,o.STATIC_DRAW),[4,4,4,2].forEach((x,w)=>{o.enableVertexAttribArray(w),o.vertexAttribIPointer(w,x,o.UNSIGNED_INT,56,16*w),o.vertexAttribDivisor(w,1)});let u=null;t&&(u=o.createBuffer(),o.bindBuffer(o.ARRAY_BUFFER,u),o.bufferData(o.ARRAY_BUFFER,t,o.STATIC_DRAW),o.enableVertexAttribArray(4),o.vertexAttribPointer(4,4,o.UNSIGNED_BYTE,!0,q,0),o.vertexAttribDivisor(4,1),o.enableVertexAttribArray(5),o.vertexAttribIPointer(5,1,o.UNSIGNED_SHORT,q,4),o.vertexAttribDivisor(5,1),o.enableVertexAttribArray(6),o.vertexAttribIPointer(6,1,o.UNSIGNED_BYTE,q,6),o.vertexAttribDivisor(6,1)),o.bindBuffer(o.ELEMENT_ARRAY_BUFFER,this.indices),o.bindVertexArray(null);let i=o.createBuffer();return o.bindBuffer(o.UNIFORM_BUFFER,i),o.bufferData(o.UNIFORM_BUFFER,ke(e),o.STATIC_DRAW),{splatCount:e.splatCount,bytes:qe(e),vao:s,records:a,attrs:u,uniforms:i}}release(e){let r=this.gl,t=e;r.deleteVertexArray(t.vao),r.deleteBuffer(t.records),t.attrs&&r.deleteBuffer(t.attrs),r.deleteBuffer(t.uniforms)}ensureFbo(e,r){let t=this.gl;if(this.fbo&&this.fbo.w===e&&this.fbo.h===r)return this.fbo;this.fbo&&(t.deleteFramebuffer(this.fbo.ms),t.deleteFramebuffer(this.fbo.resolve),this.fbo.rbs.forEach(p=>t.deleteRenderbuffer(p)));let o=t.createFramebuffer();t.bindFramebuffer(t.FRAMEBUFFER,o);let s=t.createRenderbuffer();t.bindRenderbuffer(t.RENDERBUFFER,s),t.renderbufferStorageMultisample(t.RENDERBUFFER,this.samples,t.RGBA8,e,r),t.framebufferRenderbuffer(t.FRAMEBUFFER,t.COLOR_ATTACHMENT0,t.RENDERBUFFER,s);let a=t.createRenderbuffer();t.bindRenderbuffer(t.RENDERBUFFER,a),t.renderbufferStorageMultisample(t.RENDERBUFFER,this.samples,t.DEPTH_COMPONENT32F,e,r),t.framebufferRenderbuffer(t.FRAMEBUFFER,t.DEPTH_ATTACHMENT,t.RENDERBUFFER,a);let c=t.checkFramebufferStatus(t.FRAMEBUFFER);if(c!==t.FRAMEBUFFER_COMPLETE)throw new Error(`WebGL2 framebuffer incomplete (${c})`);let u=t.createFramebuffer();t.bindFramebuffer(t.FRAMEBUFFER,u);let i=t.createRenderbuffer();return t.bindRenderbuffer(t.RENDERBUFFER,i),t.renderbufferStorage(t.RENDERBUFFER,t.RGBA8,e,r),t.framebufferRenderbuffer(t.FRAMEBUFFER,t.COLOR_ATTACHMENT0,t.RENDERBUFFER,i),this.fbo={w:e,h:r,ms:o,resolve:u,rbs:[s,a,i]},this.fbo}async draw(e){let{globals:r,background:t,nodes:o,withAttrs:s,width:a,height:c,readback:u}=e,i=this.gl;if(i.isContextLost())throw new Error("the WebGL2 context was lost");let p=this.ensureFbo(a,c);i.bindFramebuffer(i.FRAMEBUFFER,p.ms),i.viewport(0,0,a,c),i.disable(i.CULL_FACE),i.disable(i.BLEND),i.enable(i.DEPTH_TEST),i.depthFunc(i.LESS),i.depthMask(!0),i.clearColor(t[0]/255,t[1]/255,t[2]/255,1),i.clearDepth(1),i.clear(i.COLOR_BUFFER_BIT|i.DEPTH_BUFFER_BIT),i.bindBuffer(i.UNIFORM_BUFFER,this.globals),i.bufferSubData(i.UNIFORM_BUFFER,0,new Uint8Array(Pe(r,$n(r.viewProj)))),i.bindBufferBase(i.UNIFORM_BUFFER,0,this.globals),i.useProgram(this.programs[s?1:0]);for(let f of o){let m=f;i.bindBufferBase(i.UNIFORM_BUFFER,1,m.uniforms),i.bindVertexArray(m.vao),i.drawElementsInstanced(i.TRIANGLES,24,i.UNSIGNED_SHORT,0,m.splatCount)}if(i.bindVertexArray(null),i.bindFramebuffer(i.READ_FRAMEBUFFER,p.ms),i.bindFramebuffer(i.DRAW_FRAMEBUFFER,p.resolve),i.blitFramebuffer(0,0,a,c,0,0,a,c,i.COLOR_BUFFER_BIT,i.NEAREST),i.bindFramebuffer(i.READ_FRAMEBUFFER,p.resolve),i.bindFramebuffer(i.DRAW_FRAMEBUFFER,null),i.blitFramebuffer(0,0,a,c,0,0,a,c,i.COLOR_BUFFER_BIT,i.NEAREST),!u)return i.bindFramebuffer(i.FRAMEBUFFER,null),null;let x=new Uint8Array(a*c*4);i.bindFramebuffer(i.READ_FRAMEBUFFER,p.resolve),i.readPixels(0,0,a,c,i.RGBA,i.UNSIGNED_BYTE,x),i.bindFramebuffer(i.FRAMEBUFFER,null);let w=new Uint8Array(a*c*4);for(let f=0;f<c;f++)w.set(x.subarray((c-1-f)*a*4,(c-f)*a*4),f*a*4);return w}destroy(){this.gl.getExtension("WEBGL_lose_context")?.loseContext()}};var sn=`// octaplay's one shader module: the splat vertex stages (which decode the
// file's 56-byte v2 splat records), a plain triangle-mesh vertex stage and
// one shared fragment stage (headlight Blinn-Phong, two-sided, or a normal
// pass). Tests append \`shaders/decode_test.wgsl\`, a compute entry point over
// the decode functions below, to check the GPU decode against the CPU's
// \`octasplat_format::SplatRecord::decode\`.
//
// The splat path is WebGL2-compatible: the records arrive as a per-instance
// vertex buffer (no storage buffers), one instance per splat, and the shared
// 24-entry index buffer draws vertex ids 0..8 of each splat's octagon fan.
//
// The GPU contract: every module-scope \`const\` below has a Rust constant of
// the same name (the record's bit layout in \`format/src/codec.rs\`, colour and
// shading codes in \`player/src/render.rs\`, attribute bits in
// \`player/src/layout.rs\`), and the uniform structs and the instance struct
// mirror \`player/src/render.rs\` \`Globals\` / \`NodeUniforms\` and
// \`player/src/layout.rs\` \`SPLAT_LAYOUT\`. \`player/tests/gpu_contract.rs\`
// compares them all on the CPU (naga); a constant only the shader needs goes
// on that test's allow-list.

// Shading (\`Globals.mode\`, player/src/render.rs \`Shading\`).
const SHADING_LIT: u32 = 0u;
const SHADING_WORLD_NORMALS: u32 = 1u;
const SHADING_VIEW_NORMALS: u32 = 2u;
// Colour modes (\`Globals.color_mode\`, player/src/render.rs \`ColorMode::code\`).
const COLOR_MODE_RGB: u32 = 0u;
const COLOR_MODE_INTENSITY: u32 = 1u;
const COLOR_MODE_CLASSIFICATION: u32 = 2u;
const COLOR_MODE_ELEVATION: u32 = 3u;
const COLOR_MODE_NORMAL: u32 = 4u;
const COLOR_MODE_NONE: u32 = 5u;
// Bits of \`Globals.attr_mask\` (player/src/layout.rs): attributes in slot 1.
const ATTR_RGBA: u32 = 1u;
const ATTR_INTENSITY: u32 = 2u;
const ATTR_CLASSIFICATION: u32 = 4u;

struct Globals {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    // xyz: the eye in the file's local frame.
    eye: vec4<f32>,
    // Linear RGB of the neutral material (files without colour, meshes).
    base_color: vec4<f32>,
    // SHADING_*: lit, world-space normals as RGB, view-space normals as RGB.
    mode: u32,
    // 1: draw every splat halved about its centre.
    half_splats: u32,
    // Colour, COLOR_MODE_*: rgb, intensity, classification, elevation,
    // normal, none (neutral material).
    color_mode: u32,
    // Attributes present in slot 1: ATTR_* bits.
    attr_mask: u32,
    // xyz: unit up axis of the elevation ramp.
    up: vec4<f32>,
    // x, y: elevation range along \`up\`; z: intensity scale (1 / 65535).
    ramp: vec4<f32>,
};

// Per-node uniforms (one 256-byte slot per node, bound with a dynamic offset):
// player/src/render.rs \`NodeUniforms\`.
struct Node {
    // xyz: minimum corner of the node's centre quantization box.
    quant_min: vec4<f32>,
    // xyz: maximum corner.
    quant_max: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(1) @binding(0) var<uniform> node: Node;

// One 56-byte splat record (octasplat_format::SplatRecord), per instance, as
// 14 little-endian u32 words.
struct SplatRecord {
    @location(0) w0: vec4<u32>,
    @location(1) w1: vec4<u32>,
    @location(2) w2: vec4<u32>,
    @location(3) w3: vec2<u32>,
};

struct VertexOutput {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // The provoking (first) vertex of every splat triangle is the centre, so
    // this is the centre's normal across the whole triangle.
    @location(2) @interpolate(flat) centre_normal: vec3<f32>,
    // 1 at the splat centre, 0 on the octagon ring (barycentric weight of the centre).
    @location(3) centre_weight: f32,
    @location(4) color: vec4<f32>,
};

// ---- Record decode: exactly \`SplatRecord::decode\` (format/src/codec.rs), in f32.

// 32-bit words of one record (codec.rs RECORD_WORDS).
const RECORD_WORDS: u32 = 14u;
// First bit and width of each field (codec.rs BIT_*, *_BITS, FIELDS), and
// the divisors of the quantized fields (codec.rs *_MAX).
const BIT_POSITION = array<u32, 3>(0u, 21u, 42u);
const POSITION_BITS = array<u32, 3>(21u, 21u, 22u);
const POSITION_MAX = vec3<f32>(2097151.0, 2097151.0, 4194303.0);
const BIT_QUAT_IDX: u32 = 64u;
const QUAT_IDX_BITS: u32 = 2u;
const BIT_QUAT: u32 = 66u;
const QUAT_BITS: u32 = 16u;
const QUAT_MAX: f32 = 32767.0;
// 1/√2, a stored component at QUAT_MAX (codec.rs QUAT_SCALE).
const QUAT_SCALE: f32 = 0.7071067811865476;
const BIT_SCALE: u32 = 114u;
const SCALE_BITS: u32 = 12u;
const SCALE_SHIFT: u32 = 19u;
const BIT_OMEGA: u32 = 126u;
const OMEGA_BITS: u32 = 13u;
const OMEGA_MAX: f32 = 8191.0;
const BIT_LIFT_RANGE: u32 = 178u;
const LIFT_RANGE_BITS: u32 = 4u;
const BIT_LIFT: u32 = 182u;
const LIFT_BITS: u32 = 13u;
const LIFT_MAX: f32 = 4095.0;
const BIT_NORMAL: u32 = 286u;
const NORMAL_BITS: u32 = 9u;
const NORMAL_MAX: f32 = 255.0;
// Lift range per code, a multiple of the scale: 2 · 2^(−m/3) (codec.rs LIFT_RANGE).
const LIFT_RANGE = array<f32, 16>(
    2.0, 1.5874011, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026,
    0.31498026, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625,
);
// tan 22.5° = √2 − 1, correctly rounded: one f32 ulp above codec.rs S
// (f32 √2 − 1), a difference gpu_contract.rs pins (changing either side
// changes rendered pixels or encoded bytes).
const S: f32 = 0.41421356237309515;

// \`width\` (1..=32) bits starting at bit \`bit\` of the 448-bit record; a field
// may straddle two words.
fn get_bits(w: ptr<function, array<u32, RECORD_WORDS>>, bit: u32, width: u32) -> u32 {
    let i = bit >> 5u;
    let s = bit & 31u;
    var v = (*w)[i] >> s;
    if (s != 0u && s + width > 32u) {
        v = v | ((*w)[i + 1u] << (32u - s));
    }
    if (width == 32u) {
        return v;
    }
    return v & ((1u << width) - 1u);
}

// A two's complement field, sign-extended.
fn get_signed(w: ptr<function, array<u32, RECORD_WORDS>>, bit: u32, width: u32) -> i32 {
    let v = get_bits(w, bit, width);
    return bitcast<i32>(v << (32u - width)) >> (32u - width);
}

// The splat's tangent frame [κ1, κ2, n] from its smallest-three quaternion.
fn decode_frame(w: ptr<function, array<u32, RECORD_WORDS>>) -> mat3x3<f32> {
    let idx = get_bits(w, BIT_QUAT_IDX, QUAT_IDX_BITS);
    let a = max(f32(get_signed(w, BIT_QUAT, QUAT_BITS)) / QUAT_MAX, -1.0) * QUAT_SCALE;
    let b = max(f32(get_signed(w, BIT_QUAT + QUAT_BITS, QUAT_BITS)) / QUAT_MAX, -1.0) * QUAT_SCALE;
    let c = max(f32(get_signed(w, BIT_QUAT + 2u * QUAT_BITS, QUAT_BITS)) / QUAT_MAX, -1.0) * QUAT_SCALE;
    let big = sqrt(max(1.0 - a * a - b * b - c * c, 0.0));
    var q: vec4<f32>;
    if (idx == 0u) {
        q = vec4<f32>(big, a, b, c);
    } else if (idx == 1u) {
        q = vec4<f32>(a, big, b, c);
    } else if (idx == 2u) {
        q = vec4<f32>(a, b, big, c);
    } else {
        q = vec4<f32>(a, b, c, big);
    }
    q = q / sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    let x = q.x;
    let y = q.y;
    let z = q.z;
    let qw = q.w;
    return mat3x3<f32>(
        vec3<f32>(1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + qw * z), 2.0 * (x * z - qw * y)),
        vec3<f32>(2.0 * (x * y - qw * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + qw * x)),
        vec3<f32>(2.0 * (x * z + qw * y), 2.0 * (y * z - qw * x), 1.0 - 2.0 * (x * x + y * y)),
    );
}

// Vertex normal j (0 = centre, 1..8 = ring), hemi-octahedral in the frame.
fn decode_normal(w: ptr<function, array<u32, RECORD_WORDS>>, frame: mat3x3<f32>, j: u32) -> vec3<f32> {
    let bit = BIT_NORMAL + 2u * NORMAL_BITS * j;
    let u = max(f32(get_signed(w, bit, NORMAL_BITS)) / NORMAL_MAX, -1.0);
    let v = max(f32(get_signed(w, bit + NORMAL_BITS, NORMAL_BITS)) / NORMAL_MAX, -1.0);
    let px = 0.5 * (u + v);
    let py = 0.5 * (u - v);
    let pz = 1.0 - abs(px) - abs(py);
    let l = sqrt(px * px + py * py + pz * pz);
    let local = vec3<f32>(px / l, py / l, pz / l);
    return frame[0] * local.x + frame[1] * local.y + frame[2] * local.z;
}

struct Decoded {
    position: vec3<f32>,
    normal: vec3<f32>,
    centre_normal: vec3<f32>,
};

// Vertex \`vi\` (0 = centre, 1..8 = ring, \`ring(ω)\` order) of the splat whose
// record is \`w\`, in a node with centre quantization box [qmin, qmax].
fn decode_vertex(w: ptr<function, array<u32, RECORD_WORDS>>, qmin: vec3<f32>, qmax: vec3<f32>, vi: u32) -> Decoded {
    let q = vec3<f32>(
        f32(get_bits(w, BIT_POSITION[0], POSITION_BITS[0])),
        f32(get_bits(w, BIT_POSITION[1], POSITION_BITS[1])),
        f32(get_bits(w, BIT_POSITION[2], POSITION_BITS[2])),
    );
    let centre = qmin + q * (qmax - qmin) / POSITION_MAX;
    let frame = decode_frame(w);
    var out: Decoded;
    out.centre_normal = decode_normal(w, frame, 0u);
    out.normal = decode_normal(w, frame, vi);
    out.position = centre;
    if (vi == 0u) {
        return out;
    }
    let scale = bitcast<f32>(get_bits(w, BIT_SCALE, SCALE_BITS) << SCALE_SHIFT);
    let w1 = f32(get_bits(w, BIT_OMEGA, OMEGA_BITS)) / OMEGA_MAX * scale;
    let w2 = f32(get_bits(w, BIT_OMEGA + OMEGA_BITS, OMEGA_BITS)) / OMEGA_MAX * scale;
    let w3 = f32(get_bits(w, BIT_OMEGA + 2u * OMEGA_BITS, OMEGA_BITS)) / OMEGA_MAX * scale;
    let w4 = f32(get_bits(w, BIT_OMEGA + 3u * OMEGA_BITS, OMEGA_BITS)) / OMEGA_MAX * scale;
    // ring(ω), codec.rs.
    var xy: vec2<f32>;
    switch (vi) {
        case 1u: { xy = vec2<f32>(w1, -S * w4); }
        case 2u: { xy = vec2<f32>(w1, S * w2); }
        case 3u: { xy = vec2<f32>(S * w1, w2); }
        case 4u: { xy = vec2<f32>(-S * w3, w2); }
        case 5u: { xy = vec2<f32>(-w3, S * w2); }
        case 6u: { xy = vec2<f32>(-w3, -S * w4); }
        case 7u: { xy = vec2<f32>(-S * w3, -w4); }
        default: { xy = vec2<f32>(S * w1, -w4); }
    }
    var ranges = LIFT_RANGE;
    let range = ranges[get_bits(w, BIT_LIFT_RANGE, LIFT_RANGE_BITS)] * scale;
    let lift = max(f32(get_signed(w, BIT_LIFT + LIFT_BITS * (vi - 1u), LIFT_BITS)) / LIFT_MAX, -1.0) * range;
    out.position = centre + xy.x * frame[0] + xy.y * frame[1] + lift * frame[2];
    return out;
}

fn record_words(r: SplatRecord) -> array<u32, RECORD_WORDS> {
    return array<u32, RECORD_WORDS>(
        r.w0.x, r.w0.y, r.w0.z, r.w0.w,
        r.w1.x, r.w1.y, r.w1.z, r.w1.w,
        r.w2.x, r.w2.y, r.w2.z, r.w2.w,
        r.w3.x, r.w3.y,
    );
}

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

// Viridis, a perceptual ramp (polynomial fit of matplotlib's table), sRGB
// in, linear out; t in 0..1.
fn viridis(t_in: f32) -> vec3<f32> {
    let t = clamp(t_in, 0.0, 1.0);
    let c0 = vec3<f32>(0.2777273272234177, 0.005407344544966578, 0.3340998053353061);
    let c1 = vec3<f32>(0.1050930431085774, 1.404613529898575, 1.384590162594685);
    let c2 = vec3<f32>(-0.3308618287255563, 0.214847559468213, 0.09509516302823659);
    let c3 = vec3<f32>(-4.634230498983486, -5.799100973351585, -19.33244095627987);
    let c4 = vec3<f32>(6.228269936347081, 14.17993336680509, 56.69055260068105);
    let c5 = vec3<f32>(4.776384997670288, -13.74514537774601, -65.35303263337234);
    let c6 = vec3<f32>(-5.435455855934631, 4.645852612178535, 26.3124352495832);
    let srgb = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * (c5 + t * c6)))));
    return srgb_to_linear(clamp(srgb, vec3<f32>(0.0), vec3<f32>(1.0)));
}

// ASPRS LAS 1.4 standard classes 0..18 (sRGB), the usual viewer palette;
// other classes: teal.
fn class_color(c: u32) -> vec3<f32> {
    var lut = array<vec3<f32>, 19>(
        vec3<f32>(0.75, 0.75, 0.75), // 0 created, never classified
        vec3<f32>(0.60, 0.60, 0.60), // 1 unclassified
        vec3<f32>(0.63, 0.42, 0.22), // 2 ground
        vec3<f32>(0.55, 0.85, 0.35), // 3 low vegetation
        vec3<f32>(0.20, 0.70, 0.20), // 4 medium vegetation
        vec3<f32>(0.05, 0.45, 0.10), // 5 high vegetation
        vec3<f32>(0.90, 0.30, 0.20), // 6 building
        vec3<f32>(1.00, 0.00, 1.00), // 7 low point (noise)
        vec3<f32>(1.00, 0.00, 0.00), // 8 reserved (model key point)
        vec3<f32>(0.15, 0.40, 0.95), // 9 water
        vec3<f32>(0.45, 0.30, 0.45), // 10 rail
        vec3<f32>(0.30, 0.30, 0.30), // 11 road surface
        vec3<f32>(1.00, 1.00, 0.00), // 12 reserved (overlap)
        vec3<f32>(0.95, 0.80, 0.40), // 13 wire guard (shield)
        vec3<f32>(1.00, 0.60, 0.00), // 14 wire conductor (phase)
        vec3<f32>(0.80, 0.60, 0.90), // 15 transmission tower
        vec3<f32>(0.95, 0.90, 0.60), // 16 wire-structure connector
        vec3<f32>(0.50, 0.35, 0.25), // 17 bridge deck
        vec3<f32>(0.85, 0.10, 0.55), // 18 high noise
    );
    if (c < 19u) {
        return srgb_to_linear(lut[c]);
    }
    return srgb_to_linear(vec3<f32>(0.30, 0.60, 0.60));
}

// The linear colour of a splat vertex at \`pos\` with \`normal\` for the
// current colour mode; \`rgba\` (linear), \`intensity\` and \`class\` are valid
// where \`globals.attr_mask\` says so.
fn splat_color(pos: vec3<f32>, normal: vec3<f32>, rgba: vec4<f32>, intensity: u32, classification: u32) -> vec4<f32> {
    let m = globals.color_mode;
    if (m == COLOR_MODE_RGB && (globals.attr_mask & ATTR_RGBA) != 0u) {
        return rgba;
    }
    if (m == COLOR_MODE_INTENSITY && (globals.attr_mask & ATTR_INTENSITY) != 0u) {
        return vec4<f32>(viridis(f32(intensity) * globals.ramp.z), 1.0);
    }
    if (m == COLOR_MODE_CLASSIFICATION && (globals.attr_mask & ATTR_CLASSIFICATION) != 0u) {
        return vec4<f32>(class_color(classification), 1.0);
    }
    if (m == COLOR_MODE_ELEVATION) {
        let e = dot(pos, globals.up.xyz);
        return vec4<f32>(viridis((e - globals.ramp.x) / (globals.ramp.y - globals.ramp.x)), 1.0);
    }
    if (m == COLOR_MODE_NORMAL) {
        return vec4<f32>(srgb_to_linear(normal * 0.5 + 0.5), 1.0);
    }
    // COLOR_MODE_NONE, or the mode's attribute is absent.
    return globals.base_color;
}

// \`color\` is linear RGBA; \`intensity\` and \`class\` as in \`splat_color\`.
fn splat_common(r: SplatRecord, vi: u32, color: vec4<f32>, intensity: u32, classification: u32) -> VertexOutput {
    var w = record_words(r);
    let d = decode_vertex(&w, node.quant_min.xyz, node.quant_max.xyz, vi);
    var out: VertexOutput;
    out.clip = globals.view_proj * vec4<f32>(d.position, 1.0);
    out.world_pos = d.position;
    out.normal = d.normal;
    out.centre_normal = d.centre_normal;
    out.centre_weight = select(0.0, 1.0, vi == 0u);
    out.color = splat_color(d.position, d.normal, color, intensity, classification);
    return out;
}

// Files without colour: the neutral material (or elevation, normal colour).
@vertex
fn vs_splat(r: SplatRecord, @builtin(vertex_index) vi: u32) -> VertexOutput {
    return splat_common(r, vi, globals.base_color, 0u, 0u);
}

// Files with any of \`rgba8\` (sRGB, straight alpha), \`intensity\`,
// \`classification\` (player/src/layout.rs AttrLayout): per instance.
@vertex
fn vs_splat_attrs(
    r: SplatRecord,
    @location(4) rgba: vec4<f32>,
    @location(5) intensity: u32,
    @location(6) classification: u32,
    @builtin(vertex_index) vi: u32,
) -> VertexOutput {
    return splat_common(r, vi, vec4<f32>(srgb_to_linear(rgba.rgb), rgba.a), intensity, classification);
}

@vertex
fn vs_mesh(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> VertexOutput {
    var out: VertexOutput;
    out.clip = globals.view_proj * vec4<f32>(p, 1.0);
    out.world_pos = p;
    out.normal = n;
    out.centre_normal = n;
    out.centre_weight = 1.0;
    out.color = globals.base_color;
    return out;
}

// The one fragment stage of splats and meshes.
@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    var n_raw = in.normal;
    if (globals.half_splats != 0u) {
        // The splat halved about its centre c is the part of each fan triangle
        // where the centre's barycentric weight is at least 1/2; there the
        // halved splat's interpolated normal is 2 * N(x) - n_c.
        if (in.centre_weight < 0.5) {
            discard;
        }
        n_raw = 2.0 * in.normal - in.centre_normal;
    }
    var n = normalize(n_raw);
    let v = normalize(globals.eye.xyz - in.world_pos);
    // Two-sided: a normal facing away from the eye is flipped.
    if (dot(n, v) < 0.0) {
        n = -n;
    }
    if (globals.mode == SHADING_WORLD_NORMALS) {
        return vec4<f32>(n * 0.5 + 0.5, 1.0);
    }
    if (globals.mode == SHADING_VIEW_NORMALS) {
        let nv = normalize((globals.view * vec4<f32>(n, 0.0)).xyz);
        return vec4<f32>(nv * 0.5 + 0.5, 1.0);
    }
    // SHADING_LIT, headlight Blinn-Phong: the light sits at the eye, so the half vector is v.
    let ndv = max(dot(n, v), 0.0);
    let diffuse = 0.15 + 0.85 * ndv;
    let specular = 0.25 * pow(ndv, 40.0);
    let lit = in.color.rgb * diffuse + vec3<f32>(specular);
    return vec4<f32>(linear_to_srgb(clamp(lit, vec3<f32>(0.0), vec3<f32>(1.0))), 1.0);
}
`;var an={arrayStride:56,stepMode:"instance",attributes:[{format:"uint32x4",offset:0,shaderLocation:0},{format:"uint32x4",offset:16,shaderLocation:1},{format:"uint32x4",offset:32,shaderLocation:2},{format:"uint32x2",offset:48,shaderLocation:3}]},zn={arrayStride:q,stepMode:"instance",attributes:[{format:"unorm8x4",offset:0,shaderLocation:4},{format:"uint16x2",offset:4,shaderLocation:5},{format:"uint8x2",offset:6,shaderLocation:6}]},Ve=class n{info;device;context;canvasFormat;module;layout;nodeLayout;globalsBuffer;globalsGroup;indices;pipelines=new Map;targets=null;lost=null;canvas2d=null;constructor(e,r,t,o){if(this.device=e,this.info=r,e.lost.then(c=>{this.lost=`the WebGPU device was lost: ${c.message}`}),this.canvasFormat=navigator.gpu.getPreferredCanvasFormat(),this.context=null,t&&!o&&(this.canvas2d=t.getContext("2d")),t&&o)try{let c=t.getContext("webgpu");c&&(c.configure({device:e,format:this.canvasFormat,alphaMode:"opaque"}),this.context=c)}catch{this.context=null}this.module=e.createShaderModule({label:"render.wgsl",code:sn});let s=()=>({binding:0,visibility:GPUShaderStage.VERTEX|GPUShaderStage.FRAGMENT,buffer:{type:"uniform"}}),a=e.createBindGroupLayout({entries:[s()]});this.nodeLayout=e.createBindGroupLayout({entries:[s()]}),this.layout=e.createPipelineLayout({bindGroupLayouts:[a,this.nodeLayout]}),this.globalsBuffer=e.createBuffer({size:ye,usage:GPUBufferUsage.UNIFORM|GPUBufferUsage.COPY_DST}),this.globalsGroup=e.createBindGroup({layout:a,entries:[{binding:0,resource:{buffer:this.globalsBuffer}}]}),this.indices=e.createBuffer({size:we.byteLength,usage:GPUBufferUsage.INDEX|GPUBufferUsage.COPY_DST}),e.queue.writeBuffer(this.indices,0,we)}static async create(e,r=!0){if(!("gpu"in navigator)||!navigator.gpu)return"this browser has no WebGPU";let t=await navigator.gpu.requestAdapter();if(!t)return"WebGPU has no adapter";let o=await t.requestDevice(),s=t.info,a=s.isFallbackAdapter??t.isFallbackAdapter??!1,c={kind:"webgpu",vendor:s.vendor,architecture:s.architecture,description:s.description||s.device,isFallbackAdapter:a},u=new n(o,c,e,r),i=[];o.pushErrorScope("validation"),u.pipeline(!1,"rgba8unorm"),u.pipeline(!0,"rgba8unorm");let p=await o.popErrorScope();return p&&i.push(p.message),i.length?`WebGPU pipeline creation failed: ${i.join("; ")}`:u}pipeline(e,r){let t=`${e}:${r}`,o=this.pipelines.get(t);return o||(o=this.device.createRenderPipeline({label:e?"vs_splat_attrs":"vs_splat",layout:this.layout,vertex:{module:this.module,entryPoint:e?"vs_splat_attrs":"vs_splat",buffers:e?[an,zn]:[an]},primitive:{topology:"triangle-list",cullMode:"none"},depthStencil:{format:"depth32float",depthWriteEnabled:!0,depthCompare:"less"},multisample:{count:_e},fragment:{module:this.module,entryPoint:"fs_main",targets:[{format:r}]}}),this.pipelines.set(t,o)),o}upload(e){let{records:r,attrs:t}=e,o=this.device,s=(x,w)=>{let f=o.createBuffer({size:Math.ceil(x.byteLength/4)*4,usage:w|GPUBufferUsage.COPY_DST});if(x.byteLength%4===0)o.queue.writeBuffer(f,0,x);else{let m=new Uint8Array(Math.ceil(x.byteLength/4)*4);m.set(x),o.queue.writeBuffer(f,0,m)}return f},a=s(r,GPUBufferUsage.VERTEX),c=t?s(t,GPUBufferUsage.VERTEX):null,u=o.createBuffer({size:tn,usage:GPUBufferUsage.UNIFORM|GPUBufferUsage.COPY_DST});o.queue.writeBuffer(u,0,ke(e));let i=o.createBindGroup({layout:this.nodeLayout,entries:[{binding:0,resource:{buffer:u}}]});return{splatCount:e.splatCount,bytes:qe(e),records:a,attrs:c,uniforms:u,bindGroup:i}}release(e){let r=e;r.records.destroy(),r.attrs?.destroy(),r.uniforms.destroy()}ensureTargets(e,r,t){let o=this.targets;if(o&&o.w===e&&o.h===r&&o.format===t)return o;o?.msaa.destroy(),o?.depth.destroy();let s={width:e,height:r};return this.targets={w:e,h:r,format:t,msaa:this.device.createTexture({size:s,format:t,sampleCount:_e,usage:GPUTextureUsage.RENDER_ATTACHMENT}),depth:this.device.createTexture({size:s,format:"depth32float",sampleCount:_e,usage:GPUTextureUsage.RENDER_ATTACHMENT})},this.targets}async draw(e){let{globals:r,background:t,nodes:o,withAttrs:s,width:a,height:c,readback:u}=e;if(this.lost)throw new Error(this.lost);let i=this.device,p=!u&&this.context!==null;if(!u&&!p){if(!this.canvas2d)return null;let M=await this.draw({...e,readback:!0});return this.canvas2d.putImageData(new ImageData(new Uint8ClampedArray(M.buffer),a,c),0,0),null}let x=p?this.canvasFormat:"rgba8unorm",w=this.ensureTargets(a,c,x),f,m=null;p?f=this.context.getCurrentTexture():(m=i.createTexture({size:{width:a,height:c},format:"rgba8unorm",usage:GPUTextureUsage.RENDER_ATTACHMENT|GPUTextureUsage.COPY_SRC}),f=m),i.queue.writeBuffer(this.globalsBuffer,0,Pe(r));let b=i.createCommandEncoder(),h=b.beginRenderPass({colorAttachments:[{view:w.msaa.createView(),resolveTarget:f.createView(),clearValue:{r:t[0]/255,g:t[1]/255,b:t[2]/255,a:1},loadOp:"clear",storeOp:"discard"}],depthStencilAttachment:{view:w.depth.createView(),depthClearValue:1,depthLoadOp:"clear",depthStoreOp:"discard"}});h.setPipeline(this.pipeline(s,x)),h.setBindGroup(0,this.globalsGroup),h.setIndexBuffer(this.indices,"uint16");for(let M of o){let T=M;h.setBindGroup(1,T.bindGroup),h.setVertexBuffer(0,T.records),s&&T.attrs&&h.setVertexBuffer(1,T.attrs),h.drawIndexed(24,T.splatCount)}h.end();let _=null,y=Math.ceil(a*4/256)*256;if(m&&(_=i.createBuffer({size:y*c,usage:GPUBufferUsage.COPY_DST|GPUBufferUsage.MAP_READ}),b.copyTextureToBuffer({texture:m},{buffer:_,bytesPerRow:y},{width:a,height:c})),i.queue.submit([b.finish()]),!_)return await i.queue.onSubmittedWorkDone(),null;await _.mapAsync(GPUMapMode.READ);let I=new Uint8Array(_.getMappedRange()),R=new Uint8Array(a*c*4);for(let M=0;M<c;M++)R.set(I.subarray(M*y,M*y+a*4),M*a*4);return _.unmap(),_.destroy(),m?.destroy(),R}destroy(){this.device.destroy()}};var Q=["rgb","intensity","classification","elevation","normal","none"],cn=2e6,un=1.5,yt=4096;function Xn(n,e){return Math.min(Math.max(n*e*3,64<<20),8*(256<<20))}var ze=class extends Error{},oe=class extends EventTarget{canvas;url;options;state="loading";messages=[];header=null;renderer=null;camera=null;colorMode="none";halfSplats=!1;budget;sse;background;selection=null;stats={requests:0,bytesFetched:0,nodes:0,residentNodes:0,residentBytes:0,damagedNodes:0,inFlight:0,wanted:0,drawnNodes:0,drawnSplats:0,evictedNodes:0,firstFrameMs:null,firstFrameBytes:null,firstFrameResponses:null,responses:0};t0=performance.now();table=[];gpu=[];resident=[];damaged=[];loading=[];lastUsed=[];frameNo=0;attrs=null;intensityMax=65535;abort=new AbortController;dirty=!0;drawing=!1;rafPending=!1;destroyed=!1;stopped=!1;ready;constructor(e,r,t={}){super(),this.canvas=e,this.url=r,this.options=t,this.budget=Math.max(1,Math.floor(t.budget??cn)),this.sse=t.sse??un,this.background=t.background??[255,255,255],this.ready=this.start().catch(o=>this.fail(o))}whenReady(){return this.ready}whenSettled(){return new Promise((e,r)=>{let t=()=>{if(this.state==="converged")e();else if(this.state==="error")r(new Error(this.messages.join("; ")));else return!1;return this.removeEventListener("statechange",t),!0};t()||this.addEventListener("statechange",t)})}get rendererInfo(){return this.renderer?.info??null}setState(e){this.state!==e&&this.state!=="error"&&(this.state=e,this.dispatchEvent(new CustomEvent("statechange",{detail:{state:e}})),e==="converged"&&this.dispatchEvent(new CustomEvent("converged",{detail:this.stats})))}fail(e){if(this.destroyed)return;let r=e instanceof Error?e.message:String(e);this.messages.push(r),this.abort.abort(),this.state!=="error"&&(this.stopped=!0,this.renderer&&this.header&&this.camera&&this.drawFrame([],!1).catch(()=>{}),this.state="loading",this.setState("error"),this.dispatchEvent(new CustomEvent("error",{detail:{message:r}})))}progress(){this.dispatchEvent(new CustomEvent("progress",{detail:{...this.stats}}))}async fetchRange(e,r){this.stats.requests++;let t;try{t=await fetch(this.url,{headers:{Range:`bytes=${e}-${r-1}`},signal:this.abort.signal,cache:"no-store"})}catch(s){throw new Error(`cannot fetch ${this.url}: ${s instanceof Error?s.message:String(s)}`)}if(t.status===200)throw this.abort.abort(),new ze(`the server ignores Range requests (it answered 200 with the whole file to a request for bytes ${e}-${r-1}): stopped instead of downloading ${this.url} whole. Serve it from a host that supports Range (HTTP 206), e.g. \`octaplay serve\`.`);if(t.status===416)return await t.body?.cancel(),new Uint8Array(0);if(t.status!==206)throw await t.body?.cancel(),new Error(`cannot fetch ${this.url}: HTTP ${t.status} ${t.statusText}`.trim());let o;try{o=new Uint8Array(await t.arrayBuffer())}catch(s){throw new Error(`cannot read bytes ${e}-${r-1} of ${this.url}: ${s instanceof Error?s.message:String(s)}`)}if(this.stats.bytesFetched+=o.byteLength,this.stats.responses++,o.byteLength>r-e)throw new Error(`${this.url}: the server sent ${o.byteLength} bytes for a ${r-e}-byte range`);return o}async start(){let e=this.options.prefixBytes??262144,r=this.makeRenderer(),t=await this.fetchRange(0,e),o=en(t);if(o!==null&&o>t.length&&t.length===e){let u=await this.fetchRange(t.length,o),i=new Uint8Array(t.length+u.length);i.set(t),i.set(u,t.length),t=i}let s;try{s=gt(t)}catch(u){throw new Error(`${this.url}: ${u instanceof Error?u.message:String(u)}`)}if(t.length<Math.min(e,s.fileLength))throw new Error(`${this.url}: truncated: the header says ${s.fileLength} bytes, the server has ${t.length}`);this.header=s;let a=s.nodes.length;this.stats.nodes=a,this.attrs=Qn(s),this.table=St(s.nodes,this.attrs?q:null),this.gpu=new Array(a).fill(null),this.resident=new Array(a).fill(!1),this.damaged=new Array(a).fill(!1),this.loading=new Array(a).fill(!1),this.lastUsed=new Array(a).fill(0),this.colorMode=this.options.color??Yn(s);let c=await r;if(typeof c=="string")throw new Error(c);this.renderer=c,this.resize(),this.camera=this.initialCamera(),this.dispatchEvent(new CustomEvent("ready",{detail:{header:s,renderer:c.info}}));for(let u=0;u<a;u++){let i=s.nodes[u];if(i.dataOffset+i.blockBytes>t.length)break;this.accept(u,t.subarray(i.dataOffset,i.dataOffset+i.blockBytes))}this.invalidate()}async makeRenderer(){let e=this.options.renderer??"auto",r="";if(e!=="webgl2"){let o=await Ve.create(this.canvas,this.options.present??!0).catch(s=>String(s));if(typeof o!="string")return o;if(r=o,e==="webgpu")return`WebGPU is not available: ${o}`}let t=$e.create(this.canvas);return typeof t=="string"?`no WebGPU (${r||"not tried"}) and no WebGL2 (${t})`:t}initialCamera(){let e=this.header,r=this.options,t=at(e.boundsMin,e.boundsMax,this.aspect(),e.upAxis,r.fov??be);if(r.eye||r.target||r.up||r.fov!==void 0){let o=r.eye||r.target?Lt(e.boundsMin,e.boundsMax,this.aspect(),e.upAxis):t;return Ct({eye:r.eye,target:r.target,up:r.up,fov:r.fov},e.origin,o)}return t}resetView(){if(!this.header)return;let e=this.header;this.camera=at(e.boundsMin,e.boundsMax,this.aspect(),e.upAxis),this.invalidate()}topView(){if(!this.header)return;let e=this.header;this.camera=Nt(e.boundsMin,e.boundsMax,this.aspect(),e.upAxis),this.invalidate()}cycleColor(){let e=Q.indexOf(this.colorMode);this.colorMode=Q[(e+1)%Q.length],this.invalidate()}setColor(e){this.colorMode=e,this.invalidate()}setBudget(e){e>=1&&(this.budget=Math.floor(e),this.invalidate())}setSse(e){e>0&&(this.sse=e,this.invalidate())}view(){if(!this.header||!this.camera)return null;let e=this.header.origin,r=this.camera;return{eye:r.eye.map((t,o)=>t+e[o]),target:r.target.map((t,o)=>t+e[o]),up:[...r.up],fov:r.fovYDeg}}aspect(){return Math.fround(Math.max(1,this.canvas.width)/Math.max(1,this.canvas.height))}resize(){let e=globalThis.devicePixelRatio||1,r=Math.max(1,Math.round((this.canvas.clientWidth||this.canvas.width)*e)),t=Math.max(1,Math.round((this.canvas.clientHeight||this.canvas.height)*e));(this.canvas.width!==r||this.canvas.height!==t)&&(this.canvas.width=r,this.canvas.height=t),this.invalidate()}invalidate(){if(this.dirty=!0,this.rafPending||this.destroyed)return;this.rafPending=!0,(typeof requestAnimationFrame=="function"?requestAnimationFrame:r=>setTimeout(r,16))(()=>{this.rafPending=!1,this.frame()})}budgets(){let e=56+(this.attrs?q:0);return{splats:this.budget,bytes:this.options.vram??Xn(this.budget,e),node_overhead:yt,sse_px:Math.fround(this.sse)}}lastViewProj=[];selectNow(){let e=this.header,r=this.camera,t=this.aspect();this.lastViewProj=Array.from(it(r,t,e.boundsMin,e.boundsMax));let o=ot(this.table,{eye:r.eye,view_proj:this.lastViewProj,fov_y_deg:r.fovYDeg,height_px:this.canvas.height},this.budgets(),this.resident,this.damaged);this.frameNo++;for(let s of o.touched)this.lastUsed[s]=this.frameNo;return this.selection=o,o}async frame(){if(!(this.destroyed||!this.header||!this.renderer||!this.camera||this.state==="error")){if(this.drawing){this.dirty=!0;return}this.dirty=!1,this.drawing=!0;try{let e=this.selectNow(),r={bytes:this.stats.bytesFetched,responses:this.stats.responses};this.pump(e),await this.drawFrame(e.draw.map(t=>this.gpu[t]).filter(t=>t!==null),!1),this.stats.drawnNodes=e.draw.length,this.stats.drawnSplats=e.drawn_splats,this.stats.wanted=e.wanted.length,e.draw.length>0&&this.stats.firstFrameMs===null&&(this.stats.firstFrameMs=performance.now()-this.t0,this.stats.firstFrameBytes=r.bytes,this.stats.firstFrameResponses=r.responses),this.dispatchEvent(new CustomEvent("frame",{detail:{draw:e.draw,viewProj:this.lastViewProj,bytesFetched:this.stats.bytesFetched}})),this.progress(),e.wanted.length===0&&this.stats.inFlight===0?this.setState("converged"):this.setState("loading")}catch(e){this.fail(e)}finally{this.drawing=!1}this.dirty&&this.invalidate()}}async readPixels(){if(!this.renderer||!this.camera||!this.header)throw new Error("nothing loaded");let e=this.selection??this.selectNow();return await this.drawFrame(this.stopped?[]:e.draw.map(t=>this.gpu[t]).filter(t=>t!==null),!0)}drawFrame(e,r){return this.renderer.draw({globals:this.globals(),background:this.background,nodes:e,withAttrs:this.attrs!==null,width:this.canvas.width,height:this.canvas.height,readback:r})}globals(){let e=this.header,r=this.camera,t=this.aspect(),o=Zt(e.upAxis)??[0,1,0],s=[];for(let u=0;u<8;u++){let i=[u&1?e.boundsMax[0]:e.boundsMin[0],u&2?e.boundsMax[1]:e.boundsMin[1],u&4?e.boundsMax[2]:e.boundsMin[2]];s.push(Math.fround(i[0]*o[0]+i[1]*o[1]+i[2]*o[2]))}let a=Math.min(...s),c=Math.max(...s);return{viewProj:it(r,t,e.boundsMin,e.boundsMax),view:st(r),eye:r.eye,mode:0,halfSplats:this.halfSplats,colorMode:Q.indexOf(this.colorMode),attrMask:this.attrs?.mask??0,up:o,ramp:[a,Math.max(c,a+1e-6),1/Math.max(this.intensityMax,1)]}}pump(e){let r=this.header,t=this.options.maxInFlight??5,o=this.options.maxRequestBytes??4<<20,s=new Set;for(let a of e.wanted)!this.loading[a.node]&&!this.resident[a.node]&&s.add(a.node);for(let a of e.wanted){if(this.stats.inFlight>=t)break;let c=a.node;if(!s.has(c))continue;let u=c,i=c,p=r.nodes[c].blockBytes,x=w=>p+r.nodes[w].blockBytes<=o;for(;i+1<r.nodes.length&&s.has(i+1)&&x(i+1);)p+=r.nodes[++i].blockBytes;for(;u-1>=0&&s.has(u-1)&&x(u-1);)p+=r.nodes[--u].blockBytes;for(let w=u;w<=i;w++)s.delete(w),this.loading[w]=!0;this.load(u,i)}}async load(e,r,t=0){let o=this.header,s=o.nodes[e].dataOffset,a=o.nodes[r].dataOffset+o.nodes[r].blockBytes;this.stats.inFlight++;let c=null,u=null;try{c=await this.fetchRange(s,a)}catch(i){u=i}if(this.stats.inFlight--,!this.destroyed){if(u instanceof ze||this.state==="error"){this.fail(u??new Error("stopped"));return}if(u||!c){if(t<1){this.load(e,r,t+1);return}for(let i=e;i<=r;i++)this.loading[i]=!1,this.markDamaged(i,`node ${i}: ${u instanceof Error?u.message:String(u)}`);this.invalidate();return}if(c.length<a-s){this.fail(new Error(`${this.url}: truncated: the header says ${o.fileLength} bytes, but bytes ${s+c.length}-${a-1} are not there`));return}for(let i=e;i<=r;i++){this.loading[i]=!1;let p=o.nodes[i],x=p.dataOffset-s;this.accept(i,c.subarray(Math.min(x,c.length),Math.min(x+p.blockBytes,c.length)))}this.evict(),this.invalidate()}}markDamaged(e,r){this.damaged[e]=!0,this.stats.damagedNodes++;let t=`skipped ${r}`;this.messages.push(t),this.dispatchEvent(new CustomEvent("nodeerror",{detail:{node:e,message:t}}))}accept(e,r){let t=this.header,o=xt(t,e,r);if(o){this.markDamaged(e,o);return}let s=t.nodes[e],a=s.splatCount*56,c=r.subarray(0,a),u=null;this.attrs&&(u=Hn(r.subarray(a),s.splatCount,t.attributeStride,this.attrs),e===0&&this.attrs.intensity&&(this.intensityMax=Wn(u,s.splatCount))),this.gpu[e]=this.renderer.upload({records:c,attrs:u,quantMin:s.quantMin,quantMax:s.quantMax,splatCount:s.splatCount}),this.resident[e]=!0,this.stats.residentNodes++,this.stats.residentBytes+=this.table[e].bytes+yt}evict(){let e=this.budgets().bytes;if(this.stats.residentBytes<=e)return;let r=new Set(this.selection?.touched??[]);for(let o of this.selection?.wanted??[])r.add(o.node);let t=[];for(let o=1;o<this.resident.length;o++)this.resident[o]&&!r.has(o)&&t.push(o);t.sort((o,s)=>this.lastUsed[o]-this.lastUsed[s]);for(let o of t){if(this.stats.residentBytes<=e)break;this.renderer.release(this.gpu[o]),this.gpu[o]=null,this.resident[o]=!1,this.stats.residentNodes--,this.stats.residentBytes-=this.table[o].bytes+yt,this.stats.evictedNodes++}}destroy(){this.destroyed=!0,this.abort.abort();for(let e of this.gpu)e&&this.renderer?.release(e);this.renderer?.destroy()}};function Qn(n){let e=(a,c,u)=>n.attributes.find(i=>i.name===a&&i.type===c&&i.count===u),r=e("rgba8",1,4),t=e("intensity",2,1),o=e("classification",1,1),s=(r?1:0)|(t?2:0)|(o?4:0);return s?{mask:s,rgba:r,intensity:t,classification:o}:null}function Hn(n,e,r,t){let o=new Uint8Array(e*q);for(let s=0;s<e;s++){let a=s*r,c=s*q;t.rgba&&o.set(n.subarray(a+t.rgba.offset,a+t.rgba.offset+4),c),t.intensity&&(o[c+4]=n[a+t.intensity.offset],o[c+5]=n[a+t.intensity.offset+1]),t.classification&&(o[c+6]=n[a+t.classification.offset])}return o}function Wn(n,e){let r=new Uint16Array(e);for(let t=0;t<e;t++)r[t]=n[t*8+4]|n[t*8+5]<<8;return r.sort(),Math.max(r[Math.floor((e-1)*99/100)],1)}function Yn(n){if(n.attributes.some(o=>o.name==="rgba8"))return"rgb";let e=n.origin,r=Math.sqrt(e[0]*e[0]+e[1]*e[1]+e[2]*e[2])>1e4,t=n.metadata.includes('"crs"');return n.upAxis===3&&(r||t)?"elevation":"none"}function At(n,e){let r=n.split(",").map(t=>Number(t.trim()));if(r.length!==3||!r.every(Number.isFinite))throw new Error(`${e} wants 3 comma-separated numbers, got "${n}"`);return[r[0],r[1],r[2]]}function Xe(n){let e={},r=n("eye");r&&(e.eye=At(r,"eye"));let t=n("target");t&&(e.target=At(t,"target"));let o=n("up");o&&(e.up=At(o,"up"));let s=n("fov");if(s){let f=Number(s);if(!(f>0&&f<180))throw new Error(`fov wants degrees strictly between 0 and 180, got "${s}"`);e.fov=f}let a=n("color");if(a){if(!Q.includes(a))throw new Error(`color wants ${Q.join(", ")}, got "${a}"`);e.color=a}let c=n("budget");if(c){let f=Number(c);if(!(Number.isInteger(f)&&f>=1))throw new Error(`budget wants a positive integer, got "${c}"`);e.budget=f}let u=n("sse");if(u){let f=Number(u);if(!(f>0&&Number.isFinite(f)))throw new Error(`sse wants a positive number, got "${u}"`);e.sse=f}let i=n("background");if(i){let f=i.split(",").map(m=>Number(m.trim()));if(f.length!==3||!f.every(m=>Number.isInteger(m)&&m>=0&&m<=255))throw new Error(`background wants R,G,B with integers 0-255, got "${i}"`);e.background=[f[0],f[1],f[2]]}let p=n("renderer");if(p){if(!["auto","webgpu","webgl2"].includes(p))throw new Error(`renderer wants auto, webgpu or webgl2, got "${p}"`);e.renderer=p}let x=n("vram");if(x){let f=/^(\d+(?:\.\d+)?)([kKmMgG]?)$/.exec(x.trim()),b={"":1,k:1024,m:1<<20,g:1<<30}[(f?.[2]??"").toLowerCase()];if(!f||b===void 0)throw new Error(`vram wants bytes, e.g. 512M or 2G, got "${x}"`);e.vram=Math.floor(Number(f[1])*b)}let w=n("present");return w&&(e.present=w!=="0"&&w!=="false"),e}function ln(n,e,r){let t=new URLSearchParams,o=s=>s.map(a=>String(Number(a.toPrecision(9)))).join(",");return t.set("file",n),t.set("eye",o(e.eye)),t.set("target",o(e.target)),t.set("up",o(e.up)),t.set("fov",String(Number(e.fov.toPrecision(6)))),t.set("color",r.color),t.set("budget",String(r.budget)),t.set("sse",String(r.sse)),t.set("background",r.background.join(",")),t.toString().replace(/%2C/g,",")}var Qe=class extends HTMLElement{static observedAttributes=["src"];viewer=null;detach=null;canvas;message;constructor(){super();let e=this.attachShadow({mode:"open"}),r=document.createElement("style");r.textContent=":host{display:block;position:relative;width:100%;height:400px}canvas{width:100%;height:100%;display:block;outline:none}div{position:absolute;left:8px;bottom:8px;font:13px sans-serif;color:#b00;background:#fffd;padding:2px 6px}",this.canvas=document.createElement("canvas"),this.message=document.createElement("div"),this.message.hidden=!0,e.append(r,this.canvas,this.message)}connectedCallback(){this.start()}disconnectedCallback(){this.stop()}attributeChangedCallback(){this.isConnected&&this.start()}stop(){this.detach?.(),this.viewer?.destroy(),this.viewer=null}start(){this.stop();let e=this.getAttribute("src");if(this.dataset.state="loading",!e){this.dataset.state="error";return}let r=s=>{this.message.textContent=s,this.message.hidden=!1},t;try{t=Xe(s=>this.getAttribute(s))}catch(s){this.dataset.state="error",r(s instanceof Error?s.message:String(s));return}let o=new oe(this.canvas,new URL(e,document.baseURI).href,t);this.viewer=o,this.detach=pe(o),o.addEventListener("statechange",()=>this.dataset.state=o.state);for(let s of["progress","error","nodeerror","converged"])o.addEventListener(s,a=>{let c=a.detail;(s==="error"||s==="nodeerror")&&r(c.message),this.dispatchEvent(new CustomEvent(s,{detail:c}))})}};function Tt(n="osplat-viewer"){typeof customElements<"u"&&!customElements.get(n)&&customElements.define(n,Qe)}function _n(n,e={},r=""){let t=document.createElement(n);for(let[o,s]of Object.entries(e))t.setAttribute(o,s);return r&&(t.textContent=r),t}function jn(n){return n<1<<20?`${(n/1024).toFixed(0)} kB`:`${(n/(1<<20)).toFixed(1)} MB`}function Kn(){let n=document.documentElement;n.dataset.state="loading";let e=new URLSearchParams(location.search),r=document.getElementById("osplat-canvas"),t=document.getElementById("osplat-status"),o=document.getElementById("osplat-errors"),s=m=>{let b=_n("p",{class:"error"},m);o.append(b),o.hidden=!1},a=e.get("file");if(!a)return n.dataset.state="error",s("No file: open this page as index.html?file=URL-of-a-file.osplat"),null;let c;try{c=Xe(m=>e.get(m))}catch(m){return n.dataset.state="error",s(m instanceof Error?m.message:String(m)),null}let u=new oe(r,new URL(a,location.href).href,c);window.osplatViewer=u,pe(u,window);let i=document.getElementById("osplat-color");for(let m of Q)i.append(_n("option",{value:m},m));i.addEventListener("change",()=>u.setColor(i.value));let p=document.getElementById("osplat-budget");p.value=String(u.budget),p.addEventListener("change",()=>u.setBudget(Number(p.value)));let x=document.getElementById("osplat-copy"),w=document.getElementById("osplat-link");x.addEventListener("click",()=>{let m=u.view();if(!m)return;let b=ln(a,m,{color:u.colorMode,budget:u.budget,sse:u.sse,background:u.background}),h=`${location.origin}${location.pathname}?${b}`;w.value=h,w.hidden=!1,history.replaceState(null,"",`?${b}`),navigator.clipboard?.writeText(h).catch(()=>{})});let f=()=>{let m=u.stats,b=u.state;i.value=u.colorMode;let h=b==="error"?"error":b==="converged"?"done":`loading (${m.inFlight} requests in flight)`;t.textContent=`${h} · ${m.residentNodes}/${m.nodes} nodes · ${m.drawnSplats.toLocaleString("en")} splats drawn · ${jn(m.bytesFetched)} in ${m.requests} requests`+(u.rendererInfo?` · ${u.rendererInfo.kind}`:"");let _=document.getElementById("osplat-progress"),y=m.residentNodes+m.wanted+m.inFlight;_.max=Math.max(1,y),_.value=b==="converged"?_.max:m.residentNodes};return u.addEventListener("progress",f),u.addEventListener("viewchange",f),u.addEventListener("statechange",()=>{n.dataset.state=u.state,f()}),u.addEventListener("error",m=>{s(m.detail.message),f()}),u.addEventListener("nodeerror",m=>s(m.detail.message)),u}Tt();export{Q as COLOR_MODES,cn as DEFAULT_BUDGET,un as DEFAULT_SSE,K as FormatError,Qe as OsplatViewerElement,oe as Viewer,pe as attachControls,xt as checkNode,Tt as defineElement,gt as parsePrefix,Kn as runPage,ot as select,he as xxh3};
