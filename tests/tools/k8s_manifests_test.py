#!/usr/bin/python3
"""Offline checks of deploy/k8s (Kubernetes manifests) and deploy/Containerfile.

No cluster and no container engine are needed: the manifests are parsed with
PyYAML and cross-checked (names, labels and selectors, ports, probes, volumes,
ConfigMap/Secret/PVC references), the Containerfile is checked line by line.
Then a few deliberate mistakes are made in copies of the parsed documents, and
each must be caught, so a check that silently passes everything fails here.

  /usr/bin/python3 tests/tools/k8s_manifests_test.py deploy
"""
import copy
import os
import re
import shutil
import subprocess
import sys

import yaml

REQUIRED = {
    "ConfigMap": ["data"],
    "Secret": ["type"],
    "PersistentVolumeClaim": ["spec.accessModes", "spec.resources.requests.storage"],
    "Service": ["spec.selector", "spec.ports"],
    "StatefulSet": ["spec.serviceName", "spec.replicas", "spec.selector.matchLabels",
                    "spec.template.metadata.labels", "spec.template.spec.containers",
                    "spec.volumeClaimTemplates"],
    "Deployment": ["spec.replicas", "spec.selector.matchLabels",
                   "spec.template.metadata.labels", "spec.template.spec.containers"],
}


def get(obj, dotted):
    for key in dotted.split("."):
        if not isinstance(obj, dict) or key not in obj:
            return None
        obj = obj[key]
    return obj


def flag(args, name):
    """Value of --name=VALUE in a container's args (None if absent)."""
    for a in args or []:
        if a.startswith("--%s=" % name):
            return a.split("=", 1)[1]
    return None


def load_documents(k8s_dir):
    """(file, document) for every resource the kustomization lists."""
    with open(os.path.join(k8s_dir, "kustomization.yaml")) as f:
        kustomization = yaml.safe_load(f)
    docs = []
    for name in kustomization.get("resources", []):
        with open(os.path.join(k8s_dir, name)) as f:
            for d in yaml.safe_load_all(f):
                if d is not None:
                    docs.append((name, d))
    return kustomization, docs


def validate(kustomization, docs, containerfile, k8s_dir):
    errors = []

    def check(ok, msg):
        if not ok:
            errors.append(msg)

    # every yaml file in the folder is a listed resource (nothing forgotten)
    listed = set(kustomization.get("resources", []))
    on_disk = {f for f in os.listdir(k8s_dir)
               if f.endswith(".yaml") and f != "kustomization.yaml"}
    check(listed == on_disk, "kustomization resources %s != files %s" % (sorted(listed),
                                                                          sorted(on_disk)))

    by_kind = {}
    for fname, d in docs:
        where = "%s: %s/%s" % (fname, d.get("kind"), get(d, "metadata.name"))
        for field in ("apiVersion", "kind", "metadata.name"):
            check(get(d, field), "%s lacks %s" % (where, field))
        for field in REQUIRED.get(d.get("kind"), []):
            check(get(d, field) not in (None, [], {}), "%s lacks %s" % (where, field))
        check(d.get("kind") in REQUIRED, "%s: unexpected kind" % where)
        by_kind.setdefault(d.get("kind"), {})
        check(get(d, "metadata.name") not in by_kind[d.get("kind")],
              "%s defined twice" % where)
        by_kind[d.get("kind")][get(d, "metadata.name")] = d
    if errors:
        return errors

    workloads = list(by_kind.get("StatefulSet", {}).values()) + list(
        by_kind.get("Deployment", {}).values())
    check(len(by_kind.get("StatefulSet", {})) == 1, "want exactly one StatefulSet (the learner)")
    check(len(by_kind.get("Deployment", {})) == 1, "want exactly one Deployment (the actors)")
    if errors:
        return errors
    learner = next(iter(by_kind["StatefulSet"].values()))
    actors = next(iter(by_kind["Deployment"].values()))
    check(learner["spec"]["replicas"] == 1, "the learner cannot be replicated (replicas != 1)")
    check(isinstance(actors["spec"]["replicas"], int) and actors["spec"]["replicas"] >= 1,
          "actor replicas must be a positive integer")

    def labels_match(selector, labels):
        return bool(selector) and all(labels.get(k) == v for k, v in selector.items())

    for w in workloads:
        name = w["metadata"]["name"]
        check(labels_match(w["spec"]["selector"]["matchLabels"],
                           w["spec"]["template"]["metadata"]["labels"]),
              "%s: selector does not match its pod labels" % name)
    # the two workloads' pods must be told apart by their selectors
    check(not labels_match(learner["spec"]["selector"]["matchLabels"],
                           actors["spec"]["template"]["metadata"]["labels"]),
          "the learner's selector also matches actor pods")

    # learner container: port flag == containerPort == Service targetPort
    lc = learner["spec"]["template"]["spec"]["containers"][0]
    ac = actors["spec"]["template"]["spec"]["containers"][0]
    check(lc["args"][0] == "dehp-learner", "learner container does not run dehp-learner")
    check(ac["args"][0] == "dehp-actor", "actor container does not run dehp-actor")
    ports = {p.get("name"): p["containerPort"] for p in lc.get("ports", [])}
    listen = flag(lc["args"], "port")
    check(listen is not None and listen.isdigit(), "learner needs an explicit --port=N")
    listen = int(listen) if listen and listen.isdigit() else None
    check(listen in ports.values(), "learner --port=%s is not a containerPort %s" % (listen, ports))
    check(flag(lc["args"], "host") in ("0.0.0.0", "[::]", None),
          "learner must listen on all interfaces to be reachable through the Service")

    services = by_kind.get("Service", {})
    learner_labels = learner["spec"]["template"]["metadata"]["labels"]
    for sname, svc in services.items():
        check(labels_match(svc["spec"]["selector"], learner_labels),
              "Service %s does not select the learner pods" % sname)
        for p in svc["spec"]["ports"]:
            target = p.get("targetPort", p["port"])
            resolved = ports.get(target) if isinstance(target, str) else target
            check(resolved == listen, "Service %s targetPort %s != learner port %s"
                  % (sname, target, listen))
    gov = services.get(learner["spec"]["serviceName"])
    check(gov is not None, "StatefulSet serviceName %s is not a Service" % learner["spec"]["serviceName"])
    check(gov is None or gov["spec"].get("clusterIP") == "None",
          "the StatefulSet's governing Service should be headless")

    # actors: --learner=HOST:PORT names a ClusterIP Service and its port
    addr = flag(ac["args"], "learner") or ""
    m = re.fullmatch(r"([a-z0-9.-]+):(\d+)", addr)
    check(m is not None, "actor --learner=%r is not host:port" % addr)
    if m:
        svc = services.get(m.group(1).split(".")[0])
        check(svc is not None, "actor --learner host %s is not a Service" % m.group(1))
        if svc is not None:
            check(svc["spec"].get("clusterIP") != "None",
                  "actors should use the ClusterIP Service (stable across learner restarts)")
            check(int(m.group(2)) in [p["port"] for p in svc["spec"]["ports"]],
                  "actor --learner port %s is not a port of Service %s" % (m.group(2), m.group(1)))

    # probes: gRPC health on the port the learner serves
    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        port = get(lc, probe + ".grpc.port")
        check(port == listen, "learner %s must be a grpc probe on %s (got %s)"
              % (probe, listen, port))

    # both sides read the same run config, task and policy
    for f in ("policy", "task", "config"):
        check(flag(lc["args"], f) == flag(ac["args"], f),
              "learner and actors differ in --%s" % f)

    # volumes, mounts and what they refer to
    configmaps = by_kind.get("ConfigMap", {})
    secrets = by_kind.get("Secret", {})
    pvcs = by_kind.get("PersistentVolumeClaim", {})
    for w in workloads:
        name = w["metadata"]["name"]
        pod = w["spec"]["template"]["spec"]
        volumes = {v["name"]: v for v in pod.get("volumes", [])}
        claims = {t["metadata"]["name"] for t in w["spec"].get("volumeClaimTemplates", [])}
        for v in volumes.values():
            if "configMap" in v:
                check(v["configMap"]["name"] in configmaps,
                      "%s: volume %s: no ConfigMap %s" % (name, v["name"], v["configMap"]["name"]))
            if "secret" in v:
                check(v["secret"]["secretName"] in secrets,
                      "%s: volume %s: no Secret %s" % (name, v["name"], v["secret"]["secretName"]))
            if "persistentVolumeClaim" in v:
                check(v["persistentVolumeClaim"]["claimName"] in pvcs,
                      "%s: volume %s: no PVC %s" % (name, v["name"],
                                                    v["persistentVolumeClaim"]["claimName"]))
        check(pod.get("securityContext", {}).get("runAsNonRoot") is True,
              "%s: pods must run as non-root" % name)
        for c in pod["containers"]:
            check(c.get("image") == "dehp" or c.get("image", "").startswith(
                  tuple(i["newName"] for i in kustomization.get("images", []))),
                  "%s: image %s is not the kustomization's image" % (name, c.get("image")))
            for r in ("cpu", "memory"):
                check(get(c, "resources.requests." + r) is not None,
                      "%s/%s: no resources.requests.%s" % (name, c["name"], r))
            mounts = {}
            for vm in c.get("volumeMounts", []):
                check(vm["name"] in volumes or vm["name"] in claims,
                      "%s/%s: mount %s has no volume" % (name, c["name"], vm["name"]))
                check(vm["mountPath"] not in mounts.values(),
                      "%s/%s: %s mounted twice" % (name, c["name"], vm["mountPath"]))
                mounts[vm["name"]] = vm["mountPath"]
            check(any(secrets and volumes.get(n, {}).get("secret") for n in mounts),
                  "%s/%s: the TLS Secret is not mounted" % (name, c["name"]))
            # a file argument under a ConfigMap mount must be one of its keys;
            # one under a PVC mount at least lies inside a mounted volume
            for a in c.get("args", []):
                if not a.startswith("--") or "=" not in a or not a.split("=", 1)[1].startswith("/"):
                    continue
                path = a.split("=", 1)[1]
                owner = [n for n, mp in mounts.items()
                         if path == mp or path.startswith(mp.rstrip("/") + "/")]
                check(owner, "%s/%s: %s is on no mounted volume" % (name, c["name"], a))
                for n in owner:
                    cm = volumes.get(n, {}).get("configMap")
                    if cm and cm["name"] in configmaps:
                        key = os.path.relpath(path, mounts[n])
                        check(key in configmaps[cm["name"]]["data"],
                              "%s/%s: %s: ConfigMap %s has no key %s"
                              % (name, c["name"], a, cm["name"], key))
    for cm in configmaps.values():
        for key, text in cm["data"].items():
            check(isinstance(text, str) and text.strip(), "ConfigMap %s: %s is empty"
                  % (cm["metadata"]["name"], key))
    for s in secrets.values():
        check(set((s.get("stringData") or s.get("data") or {}).keys()) >=
              {"ca.crt", "tls.crt", "tls.key", "token"},
              "Secret %s lacks ca.crt / tls.crt / tls.key / token" % s["metadata"]["name"])

    errors.extend(validate_containerfile(containerfile, listen, pod_uids(workloads)))
    return errors


def pod_uids(workloads):
    return {get(w, "spec.template.spec.securityContext.runAsUser") for w in workloads}


def validate_containerfile(text, learner_port, uids):
    errors = []
    # join continuation lines; drop comments and blanks
    logical, cur = [], ""
    for line in text.splitlines():
        if not cur and (not line.strip() or line.lstrip().startswith("#")):
            continue
        cur += line.rstrip()
        if cur.endswith("\\"):
            cur = cur[:-1] + " "
            continue
        logical.append(cur.strip())
        cur = ""
    instr = [(l.split(None, 1)[0].upper(), l.split(None, 1)[1] if " " in l else "") for l in logical]
    # the base may be an ARG (deploy/build_image.sh passes a local mmdebstrap base); its
    # default is what a plain `podman build` uses, and that must be Debian 12
    defaults = {}
    for i, a in instr:
        if i == "FROM":
            break
        if i == "ARG" and "=" in a:
            k, v = a.split("=", 1)
            defaults[k.strip()] = v.strip()
    first = [i for i in instr if i[0] != "ARG"][:1]
    if first and first[0][0] == "FROM":
        base = re.sub(r"\$\{?(\w+)\}?", lambda m: defaults.get(m.group(1), m.group(0)), first[0][1])
        first = [("FROM", base)]
    if first != [("FROM", "debian:12")]:
        errors.append("Containerfile: the first instruction must be FROM debian:12, got %s" % first)
    users = [a for i, a in instr if i == "USER"]
    if not users or users[-1].split(":")[0] in ("0", "root"):
        errors.append("Containerfile: the final USER must be non-root (got %s)" % users)
    elif users[-1].split(":")[0].isdigit() and int(users[-1].split(":")[0]) not in uids:
        errors.append("Containerfile: USER %s differs from the pods' runAsUser %s" % (users[-1], uids))
    for i, a in instr:
        if i == "ADD" and re.search(r"https?://|git@", a):
            errors.append("Containerfile: ADD from a URL (%s): downloads stay in Debian packages" % a)
    runs = " ".join(a for i, a in instr if i == "RUN")
    if "tools/setup.sh" not in runs:
        errors.append("Containerfile: does not install dependencies with tools/setup.sh")
    if "cmake --build" not in runs or "cmake --install" not in runs:
        errors.append("Containerfile: does not build and install with cmake")
    if "-DDEHP_NATIVE=ON" in runs or "march=native" in runs:
        errors.append("Containerfile: -march=native binaries would not run on every node")
    entry = [a for i, a in instr if i == "ENTRYPOINT"]
    if not entry or not entry[-1].startswith("["):
        errors.append("Containerfile: needs an exec-form ENTRYPOINT")
    exposed = [a for i, a in instr if i == "EXPOSE"]
    if str(learner_port) not in " ".join(exposed).split():
        errors.append("Containerfile: EXPOSE %s missing" % learner_port)
    return errors


def mutations(kustomization, docs):
    """(what, kustomization, docs) with one deliberate mistake each."""
    def find(ds, kind, name=None):
        for _, d in ds:
            if d["kind"] == kind and (name is None or d["metadata"]["name"] == name):
                return d
        raise KeyError(kind)

    def container(ds, kind):
        return find(ds, kind)["spec"]["template"]["spec"]["containers"][0]

    def mutate(what, fn):
        k, ds = copy.deepcopy(kustomization), copy.deepcopy(docs)
        fn(k, ds)
        return what, k, ds

    def set_arg(c, name, value):
        c["args"] = [("--%s=%s" % (name, value)) if a.startswith("--%s=" % name) else a
                     for a in c["args"]]

    yield mutate("service port", lambda k, ds: find(ds, "Service", "dehp-learner")["spec"]["ports"][0]
                 .update(targetPort=50052))
    yield mutate("learner --port", lambda k, ds: set_arg(container(ds, "StatefulSet"), "port", 50052))
    yield mutate("actor --learner port", lambda k, ds: set_arg(container(ds, "Deployment"),
                                                               "learner", "dehp-learner:50052"))
    yield mutate("actor --learner host", lambda k, ds: set_arg(container(ds, "Deployment"),
                                                               "learner", "learner:50051"))
    yield mutate("probe port", lambda k, ds: container(ds, "StatefulSet")["livenessProbe"]["grpc"]
                 .update(port=8080))
    yield mutate("selector", lambda k, ds: find(ds, "Deployment")["spec"]["selector"]["matchLabels"]
                 .update({"app.kubernetes.io/component": "learnr"}))
    yield mutate("mount", lambda k, ds: container(ds, "Deployment")["volumeMounts"][0]
                 .update(name="nope"))
    yield mutate("configmap name", lambda k, ds: find(ds, "ConfigMap")["metadata"]
                 .update(name="other"))
    yield mutate("configmap key", lambda k, ds: set_arg(container(ds, "StatefulSet"), "task",
                                                        "/etc/dehp/config/missing.textproto"))
    yield mutate("secret name", lambda k, ds: find(ds, "Secret")["metadata"].update(name="x"))
    yield mutate("requests", lambda k, ds: container(ds, "Deployment")["resources"].pop("requests"))
    yield mutate("replicas", lambda k, ds: find(ds, "StatefulSet")["spec"].update(replicas=2))


CONTAINERFILE_MUTATIONS = [
    ("base image", lambda t: t.replace("ARG BASE=debian:12", "ARG BASE=ubuntu:22.04")),
    ("root user", lambda t: t.replace("USER 10001:10001", "USER root")),
    ("ADD url", lambda t: t + "\nADD https://example.org/x.tar.gz /x\n"),
    ("no setup.sh", lambda t: t.replace("/src/tools/setup.sh --build-only", "true")),
]


def main():
    deploy = sys.argv[1] if len(sys.argv) > 1 else "deploy"
    k8s_dir = os.path.join(deploy, "k8s")
    kustomization, docs = load_documents(k8s_dir)
    with open(os.path.join(deploy, "Containerfile")) as f:
        containerfile = f.read()
    errors = validate(kustomization, docs, containerfile, k8s_dir)
    for e in errors:
        print("FAIL: " + e)
    if errors:
        return 1
    print("%d documents in %d files: ok" % (len(docs), len({f for f, _ in docs})))
    print("Containerfile: ok (syntax and policy only: no container engine here)")

    missed = []
    for what, k, ds in mutations(kustomization, docs):
        if not validate(k, ds, containerfile, k8s_dir):
            missed.append(what)
    for what, fn in CONTAINERFILE_MUTATIONS:
        if not validate(kustomization, docs, fn(containerfile), k8s_dir):
            missed.append(what)
    if missed:
        print("FAIL: these deliberate mistakes went unnoticed: %s" % ", ".join(missed))
        return 1
    print("deliberate mistakes caught: %d" % (len(list(mutations(kustomization, docs))) +
                                               len(CONTAINERFILE_MUTATIONS)))

    # the entrypoint script dispatches the programs the manifests name
    with open(os.path.join(deploy, "entrypoint.sh")) as f:
        entry = f.read()
    for prog in ("dehp-learner", "dehp-actor"):
        if "exec %s" % prog not in entry:
            print("FAIL: deploy/entrypoint.sh does not run %s" % prog)
            return 1

    # kustomize, where installed, renders the base the same way
    kubectl = shutil.which("kubectl")
    if kubectl:
        out = subprocess.run([kubectl, "kustomize", k8s_dir], capture_output=True, text=True)
        if out.returncode != 0:
            print("FAIL: kubectl kustomize: " + out.stderr.strip())
            return 1
        rendered = [d for d in yaml.safe_load_all(out.stdout) if d]
        if len(rendered) != len(docs):
            print("FAIL: kustomize rendered %d documents, expected %d" % (len(rendered), len(docs)))
            return 1
        print("kubectl kustomize: %d documents rendered" % len(rendered))
    else:
        print("kubectl not installed: kustomize rendering not checked")
    print("k8s manifests test passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
