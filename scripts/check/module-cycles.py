#!/usr/bin/env python3
"""Import circles between the modules of one crate: exits 1 naming each circle.

Usage: scripts/check/module-cycles.py SRC_DIR...   (no arguments: every crate of the workspace, from cargo metadata)
A module's edges are the crate paths it names (`use crate::a::b`, `super::x`, `crate::a::f(...)`), resolved to the
module files that exist; an edge to a module's own ancestor or descendant is not counted (a parent declares its
children, and children use their parent's types), and `#[cfg(test)]` code is left out. A circle is a strongly
connected set of two or more modules.
"""
import os,re,sys,glob
from rust_source import code_without_tests
def modules(src):
    mods={}
    for f in glob.glob(src+'/**/*.rs',recursive=True):
        rel=os.path.relpath(f,src)[:-3].split(os.sep)
        if rel[-1] in ('lib','main','mod'): rel=rel[:-1]
        mods[tuple(rel)]=f
    return mods
def resolve(mods,path):
    for n in range(len(path),-1,-1):
        if tuple(path[:n]) in mods: return tuple(path[:n])
    return None
def edges(src):
    mods=modules(src); g={m:set() for m in mods}
    for m,f in mods.items():
        text=code_without_tests(f)
        # expand use trees crudely: collect paths starting with crate:: or super::
        for mt in re.finditer(r'\b((?:crate|super)(?:::(?:super|[A-Za-z_][A-Za-z0-9_]*))+)',text):
            parts=mt.group(1).split('::')
            base=list(m) if not f.endswith('mod.rs') and not f.endswith('lib.rs') else list(m)
            if parts[0]=='crate': cur=[]; parts=parts[1:]
            else:
                # super relative to module m
                cur=list(m)
                while parts and parts[0]=='super':
                    cur=cur[:-1]; parts=parts[1:]
            t=resolve(mods,cur+parts)
            if t is None or t==m: continue
            # ignore ancestors (child->parent) and descendants (parent->child)
            if t==m[:len(t)] or m==t[:len(m)]: continue
            g[m].add(t)
        # use lists like use super::{a, b}
        for mt in re.finditer(r'use\s+((?:crate|super)(?:::super)*)::\{([^}]*)\}',text):
            root=mt.group(1).split('::')
            cur=[] if root[0]=='crate' else list(m)[:len(m)-(len(root))]
            for item in mt.group(2).split(','):
                item=item.strip().split('::')[0]
                if not item: continue
                t=resolve(mods,cur+[item])
                if t is None or t==m or t==m[:len(t)] or m==t[:len(m)]: continue
                g[m].add(t)
    return g
def sccs(g):
    index={};low={};st=[];on=set();out=[];i=[0]
    def sc(v):
        index[v]=low[v]=i[0];i[0]+=1;st.append(v);on.add(v)
        for w in g[v]:
            if w not in index: sc(w);low[v]=min(low[v],low[w])
            elif w in on: low[v]=min(low[v],index[w])
        if low[v]==index[v]:
            c=[]
            while True:
                w=st.pop();on.discard(w);c.append(w)
                if w==v:break
            if len(c)>1: out.append(c)
    sys.setrecursionlimit(10000)
    for v in g:
        if v not in index: sc(v)
    return out
def workspace_crates(root):
    """Every workspace crate's src folder, as `cargo metadata` lists them."""
    import json, subprocess
    meta = json.loads(subprocess.check_output(
        ["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"], cwd=root))
    return sorted(os.path.join(os.path.dirname(p["manifest_path"]), "src") for p in meta["packages"])
bad=0
root=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
for src in (sys.argv[1:] or workspace_crates(root)):
    for c in sccs(edges(src)):
        bad+=1; print(os.path.relpath(src, root), ' <-> '.join('::'.join(x) or 'lib' for x in c))
print('module-cycles: %d import circle(s)' % bad)
sys.exit(1 if bad else 0)
