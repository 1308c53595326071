# Whether two 8-bit PNGs (grey, grey+alpha, RGB, RGBA; not interlaced) decode to the same pixels.
# Standard library only: python3 png_pixels_equal.py A.png B.png
import sys,zlib,struct
def dec(p):
    b=open(p,'rb').read(); i=8; idat=b''; 
    while i<len(b):
        n,=struct.unpack('>I',b[i:i+4]); t=b[i+4:i+8]; d=b[i+8:i+8+n]; i+=12+n
        if t==b'IHDR': w,h,bd,ct=struct.unpack('>IIBB',d[:10])
        elif t==b'IDAT': idat+=d
    bpp={2:3,6:4,0:1,4:2}[ct]*(bd//8); raw=zlib.decompress(idat); st=w*bpp
    out=bytearray(); prev=bytearray(st); k=0
    for y in range(h):
        f=raw[k]; line=bytearray(raw[k+1:k+1+st]); k+=1+st
        for x in range(st):
            a=line[x-bpp] if x>=bpp else 0; up=prev[x]; c=prev[x-bpp] if x>=bpp else 0
            if f==1: line[x]=(line[x]+a)&255
            elif f==2: line[x]=(line[x]+up)&255
            elif f==3: line[x]=(line[x]+((a+up)>>1))&255
            elif f==4:
                pa=abs(up-c); pb=abs(a-c); pc=abs(a+up-2*c)
                pr=a if pa<=pb and pa<=pc else (up if pb<=pc else c)
                line[x]=(line[x]+pr)&255
        out+=line; prev=line
    return (w,h,ct),bytes(out)
a=dec(sys.argv[1]); b=dec(sys.argv[2])
print(sys.argv[1], sys.argv[2], 'pixels equal' if a==b else 'DIFFER %s %s'%(a[0],b[0]))
