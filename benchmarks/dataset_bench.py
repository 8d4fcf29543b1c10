"""Reading and iterating a large habitat-layout PointNav dataset (synthetic, in a temp folder).

    python benchmarks/dataset_bench.py [N]     # N episodes over 10 scenes (default 20000)

Prints the time of ``PointNavDataset.from_habitat`` against plain gunzip + ``json.loads``
of the same file, of N ``next()`` on ``get_episode_iterator(seed=0,
max_scene_repeat_episodes=10)`` against habitat-lab's own iterator
(tests/oracles/habitat_iterator.py, the same draws), and of ``save``.  Ratios within one
run are the numbers to compare (the machine is shared).
"""
import gzip, json, time, math, tempfile, sys
from pathlib import Path
import numpy as np
from armp_nav.datasets import PointNavDataset
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracles import habitat_iterator as oracle
root=Path(tempfile.mkdtemp())
(root/'s').mkdir()
for k in range(10): (root/'s'/f'a{k}.glb').write_bytes(b'')
rng=np.random.default_rng(0); n=int(sys.argv[1]) if len(sys.argv) > 1 else 20000
eps=[{"episode_id":str(i),"scene_id":f"data/scene_datasets/a{i%10}.glb","start_position":rng.normal(size=3).tolist(),
      "start_rotation":[0.0,math.sin(a/2),0,math.cos(a/2)],"info":{"geodesic_distance":3.0},
      "goals":[{"position":rng.normal(size=3).tolist(),"radius":0.2}],"shortest_paths":None,"start_room":None}
     for i,a in enumerate(rng.uniform(0,2*np.pi,n))]
f=root/'v1'/'val'/'val.json.gz'; f.parent.mkdir(parents=True); f.write_bytes(gzip.compress(json.dumps({"episodes":eps}).encode()))
t=time.perf_counter(); json.loads(gzip.decompress(f.read_bytes())); tj=time.perf_counter()-t
t=time.perf_counter(); ds=PointNavDataset.from_habitat(root/'v1'/'{split}'/'{split}.json.gz', scenes_dir=root/'s', split='val'); td=time.perf_counter()-t
m=n
t=time.perf_counter(); it=ds.get_episode_iterator(seed=0, max_scene_repeat_episodes=10); [next(it) for _ in range(m)]; ti=time.perf_counter()-t
oracle.use_generator(np.random.default_rng(0))
t=time.perf_counter(); it=oracle.EpisodeIterator(list(ds.episodes), shuffle=True, max_scene_repeat_episodes=10); [next(it) for _ in range(m)]; to=time.perf_counter()-t
t=time.perf_counter(); ds.save(root/'out.json.gz'); ts=time.perf_counter()-t
print(f"{n} episodes, 10 scenes: gunzip+json.loads {tj:.2f} s; PointNavDataset.from_habitat {td:.2f} s ({td/tj:.1f}x json); "
      f"{m} next() with cap 10: ours {ti:.2f} s, habitat-lab's {to:.2f} s ({to/ti:.1f}x); save {ts:.2f} s")
