# How close the upper arms come to candidate shoulder lock axes (chest frame, right arm mirrored):
# python tools/shoulder_lock_distance.py [SHARED_DIR [CORPUS_DIR]] (defaults: ../shared, and a
# corpus made by `reindiffuse synth --out /tmp/c --count 200 --seed 3`); numbers in docs/robot.md.
import numpy as np, glob, os, sys
def ros(v): return np.stack([v[...,2],v[...,0],v[...,1]],-1)
def load(paths):
    out=[]
    for p in paths:
        j=ros(np.load(p).astype(np.float64))
        z=j[:,12]-j[:,9]; z/=np.linalg.norm(z,axis=-1,keepdims=True)
        y=j[:,13]-j[:,14]; y-=z*(y*z).sum(-1,keepdims=True); y/=np.linalg.norm(y,axis=-1,keepdims=True)
        x=np.cross(y,z)
        R=np.stack([x,y,z],-1) # columns
        for s,e,sign in ((16,18,1),(17,19,-1)):
            d=j[:,e]-j[:,s]; d/=np.linalg.norm(d,axis=-1,keepdims=True)
            l=np.einsum('tij,ti->tj',R,d); l[:,1]*=sign  # mirror right arm to left
            out.append(l)
    return np.concatenate(out)
shared=sys.argv[1] if len(sys.argv)>1 else os.path.join(os.path.dirname(__file__),'..','..','shared')
corpus=sys.argv[2] if len(sys.argv)>2 else '/tmp/c'
sets={'real':[os.path.join(shared,'reference/humanml3d/new_joints/012314.npy')],
'mdm':sorted(glob.glob(os.path.join(shared,'reference/mdm_outputs/*.npy'))),
'synth':sorted(glob.glob(os.path.join(corpus,'new_joints/*.npy')))}
cands={'+-y (lateral, before)':[0,1,0],'+-x (forward)':[1,0,0],'(-1,-1,1)/sqrt3':[-1,-1,1],'(1,-1,-1) fwd-med-down (now)':[1,-1,-1],'(-1,1,1) back-lat-up':[-1,1,1],'(-1,0,1) back-up':[-1,0,1],'(0,-1,1) med-up':[0,-1,1]}
for name,ps in sets.items():
    d=load(ps)
    print(name,len(d),'mean dir',d.mean(0).round(2))
    for cn,a in cands.items():
        a=np.array(a,float); a/=np.linalg.norm(a)
        ang=np.degrees(np.arccos(np.clip(np.abs(d@a),0,1)))
        print('  %-26s within 10deg %.4f within 20deg %.4f min %.1f'%(cn,(ang<10).mean(),(ang<20).mean(),ang.min()))
