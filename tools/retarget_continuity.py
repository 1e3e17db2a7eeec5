# Usage: python tools/retarget_continuity.py urdf/humanoid.urdf "DIR/*.json" ... (TRAJ.json files of
# `reindiffuse retarget`); numbers in docs/robot.md, "Continuity".
# Continuity stats of reindiffuse retarget TRAJ.json files: per revolute joint-frame |delta q|;
# fast = > 0.5 rad/frame; excess = fast and > 3x the ball's own rotation angle in that frame
# (angles spinning while the joint barely moves: gimbal lock), FK errors.
import json, sys, glob, collections, numpy as np
import xml.etree.ElementTree as ET
def axes_of(urdf):
    ax={}
    for j in ET.parse(urdf).getroot().iter('joint'):
        if j.get('type')=='revolute':
            a=np.array([float(x) for x in j.find('axis').get('xyz').split()]); ax[j.get('name')]=a/np.linalg.norm(a)
    return ax
def rot(a,t):
    K=np.array([[0,-a[2],a[1]],[a[2],0,-a[0]],[-a[1],a[0],0]])
    return np.eye(3)+np.sin(t)*K+(1-np.cos(t))*K@K
def stats(files, ax):
    fast=exc=tot=0; mx=(0,''); fkm=[]; fkx=0; byj=collections.Counter(); bye=collections.Counter()
    for f in files:
        d=json.load(open(f)); names=[n for n in d['joint_names'] if n in ax]
        balls=collections.OrderedDict()
        for n in names: balls.setdefault(n.rsplit('_',1)[0],[]).append(n)
        fr=d['frames']
        for i in range(1,len(fr)):
            a,b=fr[i-1]['positions'],fr[i]['positions']
            for bn,js in balls.items():
                Ra=np.eye(3); Rb=np.eye(3)
                for n in js: Ra=Ra@rot(ax[n],a[n]); Rb=Rb@rot(ax[n],b[n])
                w=np.arccos(np.clip((np.trace(Ra.T@Rb)-1)/2,-1,1))
                for n in js:
                    dd=abs(a[n]-b[n]); tot+=1
                    if dd>0.5:
                        fast+=1; byj[n]+=1
                        if dd>3*w: exc+=1; bye[n]+=1
                    if dd>mx[0]: mx=(dd,'%s f%d %s ball %.3f'%(f.split('/')[-1],i,n,w))
        fkm.append((d['fk_error']['mean_m'],len(fr))); fkx=max(fkx,d['fk_error']['max_m'])
    mean=sum(m*n for m,n in fkm)/sum(n for m,n in fkm)
    return 'fast %d/%d = %.4f%%, of which > 3x ball speed %d = %.4f%%; max %.3f rad (%s); FK mean %.5f max %.5f\n   fast by joint %s\n   excess by joint %s'%(fast,tot,100*fast/max(tot,1),exc,100*exc/max(tot,1),mx[0],mx[1],mean,fkx,dict(byj.most_common(6)),dict(bye.most_common(6)))
ax=axes_of(sys.argv[1])
for g in sys.argv[2:]:
    print(g, stats(sorted(glob.glob(g)), ax))
