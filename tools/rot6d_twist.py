# Usage: python tools/rot6d_twist.py new_joint_vecs/012314.npy new_joints/012314.npy (numbers in
# docs/robot.md, "Twist and the 6-D rotations of the features").
# What HumanML3D's 6-D rotations say about limb twist (docs/robot.md). Joint c's rot6d is the
# local rotation of the bone parent(c) -> c (inverse_kinematics_np: qbetween(raw offset, bone)
# composed along the chain from the root heading).
import numpy as np, sys
raw=np.array([[0,0,0],[1,0,0],[-1,0,0],[0,1,0],[0,-1,0],[0,-1,0],[0,1,0],[0,-1,0],[0,-1,0],[0,1,0],[0,0,1],[0,0,1],[0,1,0],[1,0,0],[-1,0,0],[0,0,1],[0,-1,0],[0,-1,0],[0,-1,0],[0,-1,0],[0,-1,0],[0,-1,0]],float)
chains=[[0,2,5,8,11],[0,1,4,7,10],[0,3,6,9,12,15],[9,14,17,19,21],[9,13,16,18,20]]
names=['pelvis','left_hip','right_hip','spine1','left_knee','right_knee','spine2','left_ankle','right_ankle','spine3','left_foot','right_foot','neck','left_collar','right_collar','head','left_shoulder','right_shoulder','left_elbow','right_elbow','left_wrist','right_wrist']
def m6(c):
    x=c[...,0:3]; y=c[...,3:6]
    x=x/np.linalg.norm(x,axis=-1,keepdims=True); z=np.cross(x,y); z/=np.linalg.norm(z,axis=-1,keepdims=True); y=np.cross(z,x)
    return np.stack([x,y,z],-1)
def qmat(q):
    w,x,y,z=q[...,0],q[...,1],q[...,2],q[...,3]
    return np.stack([np.stack([1-2*(y*y+z*z),2*(x*y-z*w),2*(x*z+y*w)],-1),np.stack([2*(x*y+z*w),1-2*(x*x+z*z),2*(y*z-x*w)],-1),np.stack([2*(x*z-y*w),2*(y*z+x*w),1-2*(x*x+y*y)],-1)],-2)
def between(u,v):
    # minimal rotation matrix u->v (rows of v)
    v=v/np.linalg.norm(v,axis=-1,keepdims=True); u=u/np.linalg.norm(u)
    ax=np.cross(u,v); s=np.linalg.norm(ax,axis=-1); c=v@u
    out=[]
    for a,si,ci in zip(ax,s,c):
        if si<1e-9: out.append(np.eye(3) if ci>0 else -np.eye(3)); continue
        k=a/si; K=np.array([[0,-k[2],k[1]],[k[2],0,-k[0]],[-k[1],k[0],0]])
        out.append(np.eye(3)+si*K+(1-ci)*K@K)
    return np.array(out)
def ang(R):
    return np.degrees(np.arccos(np.clip((np.trace(R,axis1=-2,axis2=-1)-1)/2,-1,1)))
f=np.load(sys.argv[1]).astype(float); j=np.load(sys.argv[2]).astype(float)
T=len(f)
rot=m6(f[:,67:193].reshape(T,21,6))            # local rotations of joints 1..21
rv=f[:,0]; a=np.concatenate([[0],np.cumsum(rv[:-1])])
root=qmat(np.stack([np.cos(a),0*a,np.sin(a),0*a],-1))
G={}
for ch in chains:
    R=root if ch[0]==0 else G[ch[0]]
    if ch[0]!=0: R=root   # HumanML3D starts every chain from the root heading
    for c in ch[1:]:
        R=R@rot[:,c-1]; G[c]=R
# 1) Is each bone's global 6-D rotation the minimal arc from the raw offset (swing only)?
dev=[]
for c in range(1,22):
    B=between(raw[c], j[:,c]-j[:,[0,0,0,0,1,2,3,4,5,6,7,8,9,9,9,12,13,14,16,17,18,19][c]])
    dev.append(ang(np.einsum('tji,tjk->tik',G[c],B)))
dev=np.array(dev)
print('6-D global rotation vs qbetween(raw offset, bone): median %.4f deg, p99 %.4f, max %.4f'%(np.median(dev),np.percentile(dev,99),dev.max()))
# 2) Twist of the 6-D frame about the limb vs the bend plane of the next joint (front = the part
# of the distal bone normal to the limb; elbows bend forward, knees backward).
def hml_front(G):  # HumanML3D +Z (forward) of the frame
    return G[:,:,2]
for limb,(c_bone,nxt,sign) in {'left upper arm':(18,20,1),'right upper arm':(19,21,1),'left thigh':(4,7,-1),'right thigh':(5,8,-1)}.items():
    p=[0,0,0,0,1,2,3,4,5,6,7,8,9,9,9,12,13,14,16,17,18,19]
    bone=j[:,c_bone]-j[:,p[c_bone]]; dist=j[:,nxt]-j[:,c_bone]
    bn=bone/np.linalg.norm(bone,axis=-1,keepdims=True)
    perp=lambda v: (lambda w: w/np.linalg.norm(w,axis=-1,keepdims=True))(v-bn*(v*bn).sum(-1,keepdims=True))
    bend=np.degrees(np.arccos(np.clip((bn*dist).sum(-1)/np.linalg.norm(dist,axis=-1),-1,1)))
    f6=perp(hml_front(G[c_bone])); fb=perp(sign*dist)
    tw=np.degrees(np.arctan2((np.cross(f6,fb)*bn).sum(-1),(f6*fb).sum(-1)))
    m=bend>30
    print('%-16s frames bent > 30 deg: %3d; twist of the bend plane from the 6-D frame: median |.| %.1f deg, p90 %.1f, range [%.1f, %.1f]'%(limb,m.sum(),np.median(np.abs(tw[m])) if m.any() else -1,np.percentile(np.abs(tw[m]),90) if m.any() else -1,tw[m].min() if m.any() else 0,tw[m].max() if m.any() else 0))
