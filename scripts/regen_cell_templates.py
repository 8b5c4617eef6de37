import sys, yaml
from planning_core.cell import default_cell
class D(yaml.SafeDumper): pass
def rep_list(d, v):
    flow = all(not isinstance(x,(dict,list)) for x in v)
    return d.represent_sequence('tag:yaml.org,2002:seq', v, flow_style=flow)
D.add_representer(list, rep_list)
def rep_dict(d, v):
    flow = all(not isinstance(x,(dict,list)) for x in v.values())
    return d.represent_mapping('tag:yaml.org,2002:map', v.items(), flow_style=flow)
D.add_representer(dict, rep_dict)
def gen(stage):
    d = default_cell(stage).model_dump(mode="json")
    out = yaml.dump(d, Dumper=D, sort_keys=False, width=100)
    return out.replace("  robot: false\n", "  robot: false  # true: the two arms flip the product with their grippers when the flip plans\n")
for stage, name in [(True,"default_cell.yaml"),(False,"default_cell_no_stage.yaml")]:
    path=f"planning_core/cell/data/{name}"
    old=open(path).read()
    lines=old.splitlines(keepends=True)
    i=next(k for k,l in enumerate(lines) if l.startswith("schema_version"))
    header="".join(lines[:i])
    body=gen(stage)
    if sys.argv[1]=="check":
        print(name, body==old[len(header):])
        if body!=old[len(header):]:
            import difflib; print("".join(list(difflib.unified_diff(old[len(header):].splitlines(1), body.splitlines(1)))[:60]))
    else:
        open(path,"w").write(header+body)
