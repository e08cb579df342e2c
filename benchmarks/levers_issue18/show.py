import json, sys
for path in sys.argv[1:]:
    for l in open(path):
        d = json.loads(l)
        print(f"{d['name']:28s} f {d['f']:6.2f} E {d['E']:5.2f} epsg {d['eps_gauge']:.5f} r {d['r']:.2f} nu {d['nu']:.3f} de80 {d['de80']} k {d.get('k')} ft {d.get('ft')} ratio {d.get('ratio')} {d['wall_s']}s")
