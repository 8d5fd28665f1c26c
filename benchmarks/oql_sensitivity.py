"""OQL sensitivity to the learning-rate schedule and eta (32 seeds, 100k steps, chain and taxi).

Not part of the DAG: a check of whether OQL's weak showing in our Fig. 3 depends on the
unstated learning rate. Run: python benchmarks/oql_sensitivity.py  (about 1 minute).
Columns: alpha = alpha_init * n(s,a)^-exp; fraction of seeds that saw the max reward;
median steps to it (censored at the budget); mean exact greedy return at the end.
"""
import numpy as np
from obe.environments import chain, taxi
from obe.algorithms.tabular import *
for m,T in [(chain(),100000),(taxi(),100000)]:
  for ai,ae,eta in [(1,.3,10),(1,.3,100),(1,.3,1),(1,.6,10),(0.5,.3,10),(0.9,0.5,10),(0.2,0,10)]:
    h=TabularHyper("oql",10,float(eta),0.0,2.0,1.0,float(ai),float(ae),1.0,0.5,1.0)
    st,rngs=init_block(h,m,range(32))
    rs=np.zeros(32); rc=np.zeros(32,np.int64)
    run_chunk(h,m,st,rngs,T,rs,rc); ev=evaluate_block(st,m).mean()
    fm=st.first_max
    print(m.name,"alpha_init",ai,"exp",ae,"eta",eta,"reached",(fm>0).mean(),"median",np.median(np.where(fm>0,fm,T)),"final eval",round(ev,3), flush=True)
