#!/usr/bin/python3
"""Status of a running dehp-learner (dehp.v1.Learner/GetStatus), for people or scripts.

  dehp_status.py [--learner=HOST:PORT] [--json] [--watch SECONDS [--count N]]
                 [--token_file=PATH] [--tls_ca=PEM] [--tls_cert=PEM --tls_key=PEM]
                 [--tls_server_name=NAME]
                 [--timeout SECONDS] [--proto_root=DIR]

Prints the same "key: value" lines as `dehp status`, or with --json the
LearnerStatus as one JSON object per line (proto field names; 64-bit integers
are JSON numbers, every field present). --watch repeats every SECONDS until
Ctrl-C (or --count polls); errors during --watch are printed and polling goes on.

--token_file sends gRPC metadata `authorization: Bearer <file contents, stripped>`.
--tls_ca/--tls_cert/--tls_key switch to TLS (the flag names of `dehp status`;
--ca/--cert/--key/--server_name still work): --tls_ca is the PEM bundle that
signs the learner's certificate (default: the system roots), --tls_cert/--tls_key
a client certificate (mutual TLS). Without any of them the channel is plaintext.

Exit status (the same as `dehp status`): 0 ok; 2 the learner is unreachable (UNAVAILABLE or no answer within
--timeout) or bad usage; 1 any other failure (the learner refused the call, e.g.
UNAUTHENTICATED; unreadable token or PEM file; Python stubs could not be made).

As a module (tools/python on sys.path):

  from dehp_status import get_status
  s = get_status("127.0.0.1:50051")          # dict, keys as in service.proto
  s["version"], s["iteration"], [a["actor_id"] for a in s["actors"]]

get_status raises StatusError (with .unreachable and .code) on failure.

The Python stubs are generated on first use from proto/dehp/v1/*.proto into a
cache directory ($XDG_CACHE_HOME/dehp/python-stubs-<hash>, else
/tmp/dehp-python-stubs-<uid>-<hash>), with protoc + grpc_python_plugin
(Debian protobuf-compiler, protobuf-compiler-grpc) or else
`python3 -m grpc_tools.protoc`. Runtime: Debian python3-grpcio, python3-protobuf.
"""

import argparse
import glob
import hashlib
import importlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
_DEFAULT_PROTO_ROOT = os.path.normpath(os.path.join(_HERE, "..", "..", "proto"))

_stubs = None  # (service_pb2, service_pb2_grpc, json_format) once loaded


class StatusError(Exception):
    """GetStatus failed. `unreachable` is True when the learner could not be reached."""

    def __init__(self, message, unreachable=False, code=None):
        super().__init__(message)
        self.unreachable = unreachable
        self.code = code  # grpc.StatusCode or None (a local error)


def _import_grpc():
    try:
        import grpc  # noqa: F401
        from google.protobuf import json_format  # noqa: F401
    except ImportError as e:
        raise StatusError(
            f"python3 gRPC/protobuf modules missing ({e}); on Debian: "
            "apt-get install python3-grpcio python3-protobuf (or run tools/setup.sh)")
    return grpc


def _proto_root(proto_root=None):
    root = proto_root or os.environ.get("DEHP_PROTO_ROOT") or _DEFAULT_PROTO_ROOT
    if not os.path.isfile(os.path.join(root, "dehp", "v1", "service.proto")):
        raise StatusError(f"no dehp/v1/service.proto under {root}; pass --proto_root=DIR or set "
                          "DEHP_PROTO_ROOT to the repository's proto/ directory")
    return root


def _proto_files(root):
    """dehp/v1/*.proto, relative to root (service.proto imports its siblings)."""
    return sorted(os.path.relpath(f, root)
                  for f in glob.glob(os.path.join(root, "dehp", "v1", "*.proto")))


def _cache_dir(root):
    import google.protobuf
    import grpc
    h = hashlib.sha256()
    # the generated code must suit this runtime, so the runtime versions are part of the key
    h.update(f"protobuf {google.protobuf.__version__} grpc {grpc.__version__}\n".encode())
    for f in _proto_files(root):
        with open(os.path.join(root, f), "rb") as fh:
            h.update(f.encode() + b"\0" + fh.read() + b"\0")
    digest = h.hexdigest()[:16]
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        return os.path.join(xdg, "dehp", f"python-stubs-{digest}")
    return os.path.join(tempfile.gettempdir(), f"dehp-python-stubs-{os.getuid()}-{digest}")


def _generators(root, out):
    """Candidate protoc command lines, best first."""
    protos = [os.path.join(root, f) for f in _proto_files(root)]
    cmds = []
    protoc, plugin = shutil.which("protoc"), shutil.which("grpc_python_plugin")
    if protoc and plugin:
        cmds.append([protoc, f"-I{root}", f"--python_out={out}", f"--grpc_python_out={out}",
                     f"--plugin=protoc-gen-grpc_python={plugin}"] + protos)
    # grpc_tools bundles its own protoc; Debian 12's (3.5.1) is too old for proto3 `optional`
    cmds.append([sys.executable, "-m", "grpc_tools.protoc", f"-I{root}", f"--python_out={out}",
                 f"--grpc_python_out={out}"] + protos)
    return cmds


def _generate(root, final):
    parent = os.path.dirname(final)
    os.makedirs(parent, mode=0o700, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".tmp-", dir=parent)
    try:
        errors = []
        for cmd in _generators(root, tmp):
            r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            if r.returncode == 0:
                break
            first = (r.stdout.strip().splitlines() or ["exit %d" % r.returncode])[0]
            errors.append(f"{os.path.basename(cmd[0])} {' '.join(cmd[1:3])}: {first}")
        else:
            raise StatusError("cannot generate Python stubs from " + root + ": " +
                              "; ".join(errors) + " (tools/setup.sh installs protobuf-compiler "
                              "protobuf-compiler-grpc)")
        for d in ("dehp", os.path.join("dehp", "v1")):
            open(os.path.join(tmp, d, "__init__.py"), "a").close()
        try:
            os.rename(tmp, final)  # atomic; another process may have won the race
        except OSError:
            if not os.path.isdir(final):
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def load_stubs(proto_root=None):
    """Returns (service_pb2, service_pb2_grpc), generating them if needed."""
    global _stubs
    if _stubs is None:
        _import_grpc()
        from google.protobuf import json_format
        root = _proto_root(proto_root)
        cache = _cache_dir(root)
        if os.path.isdir(cache) and os.stat(cache).st_uid != os.getuid():
            raise StatusError(f"stub cache {cache} belongs to another user; set XDG_CACHE_HOME")
        if not os.path.isfile(os.path.join(cache, "dehp", "v1", "service_pb2_grpc.py")):
            try:
                _generate(root, cache)
            except OSError as e:
                raise StatusError(f"cannot write the Python stubs to {cache}: {e}")
        sys.path.insert(0, cache)
        try:
            pb2 = importlib.import_module("dehp.v1.service_pb2")
            pb2_grpc = importlib.import_module("dehp.v1.service_pb2_grpc")
        except Exception as e:  # e.g. stubs that do not suit this protobuf runtime
            raise StatusError(f"cannot import the Python stubs in {cache}: {e}")
        finally:
            sys.path.remove(cache)
        _stubs = (pb2, pb2_grpc, json_format)
    return _stubs[0], _stubs[1]


def _read(path, what):
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as e:
        raise StatusError(f"cannot read {what} {path}: {e.strerror}")


def _int64_to_int(descriptor, d):
    """MessageToDict writes (u)int64 as strings (proto3 JSON); turn them back into ints."""
    from google.protobuf.descriptor import FieldDescriptor as F
    wide = (F.TYPE_INT64, F.TYPE_UINT64, F.TYPE_SINT64, F.TYPE_FIXED64, F.TYPE_SFIXED64)
    for field in descriptor.fields:
        if field.name not in d:
            continue
        v = d[field.name]
        repeated = field.label == F.LABEL_REPEATED
        if field.type in wide:
            d[field.name] = [int(x) for x in v] if repeated else int(v)
        elif field.type == F.TYPE_MESSAGE and not field.message_type.GetOptions().map_entry:
            for m in (v if repeated else [v]):
                _int64_to_int(field.message_type, m)
    return d


def _to_dict(msg, json_format):
    try:
        d = json_format.MessageToDict(msg, preserving_proto_field_name=True,
                                      including_default_value_fields=True)
    except TypeError:  # protobuf >= 5.26 renamed the option
        d = json_format.MessageToDict(msg, preserving_proto_field_name=True,
                                      always_print_fields_with_no_presence=True)
    return _int64_to_int(msg.DESCRIPTOR, d)


def make_channel(learner, ca=None, cert=None, key=None, server_name=None):
    """A grpc.Channel to `learner`: TLS when any of ca/cert/key (PEM file paths) is given."""
    grpc = _import_grpc()
    options = [("grpc.enable_http_proxy", 0)]
    if server_name:
        options.append(("grpc.ssl_target_name_override", server_name))
    if not (ca or cert or key):
        return grpc.insecure_channel(learner, options=options)
    if bool(cert) != bool(key):
        raise StatusError("--cert and --key go together (a client certificate and its key)")
    creds = grpc.ssl_channel_credentials(
        root_certificates=_read(ca, "CA file") if ca else None,
        private_key=_read(key, "key file") if key else None,
        certificate_chain=_read(cert, "certificate file") if cert else None)
    return grpc.secure_channel(learner, creds, options=options)


def read_token(token_file):
    token = _read(token_file, "token file").decode("utf-8", "replace").strip()
    if not token:
        raise StatusError(f"token file {token_file} is empty")
    return token


def get_status(learner="localhost:50051", token=None, token_file=None, ca=None, cert=None,
               key=None, server_name=None, timeout=5.0, proto_root=None, channel=None):
    """One GetStatus call; returns the LearnerStatus as a dict (proto field names)."""
    grpc = _import_grpc()
    pb2, pb2_grpc = load_stubs(proto_root)
    if token_file and not token:
        token = read_token(token_file)
    metadata = [("authorization", f"Bearer {token}")] if token else None
    own = channel is None
    if own:
        channel = make_channel(learner, ca=ca, cert=cert, key=key, server_name=server_name)
    try:
        stub = pb2_grpc.LearnerStub(channel)
        reply = stub.GetStatus(pb2.StatusRequest(), timeout=timeout, metadata=metadata)
    except grpc.RpcError as e:
        code = e.code()
        details = (e.details() or "").strip().splitlines()
        details = details[0] if details else ""
        if code in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED):
            raise StatusError(f"learner {learner} unreachable ({code.name}: {details})",
                              unreachable=True, code=code)
        raise StatusError(f"learner {learner}: {code.name}: {details}", code=code)
    finally:
        if own:
            channel.close()
    return _to_dict(reply, _stubs[2])


def format_status(s, learner):
    """The `dehp status` text for a get_status dict: the same keys, in the same order."""
    def g(v):
        return f"{float(v):g}"

    def join(xs, fmt=str):
        return " ".join(fmt(x) for x in xs)

    lines = [
        f"learner: {learner}",
        f"mode: {s['mode']}",
        f"max_policy_lag: {s['max_policy_lag']}",
        f"version: {s['version']}",
        f"iteration: {s['iteration']} of {s['target_iterations']}",
        f"training_done: {'true' if s['training_done'] else 'false'}",
        f"uptime_seconds: {float(s['uptime_seconds']):.1f}",
        f"env_steps: {s['env_steps']}",
        f"chunks: {s['chunks']}",
        f"episodes: {s['episodes']}",
        f"env_steps_per_second: {float(s['env_steps_per_second']):.1f}",
        f"chunks_per_second: {float(s['chunks_per_second']):.1f}",
        f"rolling_success: {float(s['rolling_success']):.4f}",
        f"rolling_stage_success: {float(s['rolling_stage_success']):.4f}",
        "stage_success: " + join(s["rolling_stage_success_by_stage"], g),
        f"mean_h: {float(s['mean_h']):.3f}",
        "horizon_histogram: " + join(s["horizon_histogram"]),
        f"policy_loss: {float(s['policy_loss']):.6f}",
        f"value_loss: {float(s['value_loss']):.6f}",
        f"entropy: {float(s['entropy']):.4f}",
        f"approx_kl: {float(s['approx_kl']):.6f}",
        f"explained_variance: {float(s['explained_variance']):.4f}",
        "used_lag_histogram: " + join(s["used_lag_histogram"]),
    ]
    for key in ("buffered_chunks", "stale_chunks", "duplicate_chunks",
                "dropped_incarnation_chunks", "rejected_batches", "evicted_actors",
                "rejected_requests", "deadline_iterations", "late_chunks", "refused_takeovers",
                "checkpoint_failures", "listener_restarts"):
        lines.append(f"{key}: {s[key]}")
    lines.append(f"actors: {len(s['actors'])}")
    if s.get("checkpoint_error"):
        lines.append(f"checkpoint_error: {s['checkpoint_error']}")
    lines.append(f"evaluations: {s['evaluations']}")
    if s["evaluations"] > 0:
        for key in ("last_evaluation", "best_evaluation"):
            e = s.get(key, {})
            lines.append(f"{key}: version {e.get('version', 0)}, "
                         f"success {float(e.get('success', 0)):.4f}, "
                         f"stage_success {float(e.get('stage_success', 0)):.4f}, "
                         f"mean_h {float(e.get('mean_h', 0)):.3f}, "
                         f"episodes {e.get('episodes', 0)}")
    for a in s["actors"]:
        lines.append(f"actor {a['actor_id']}: {'alive' if a['alive'] else 'silent'}, "
                     f"address {a['address']}, incarnation {a['incarnation_id']:016x}, "
                     f"seen {float(a['seconds_since_seen']):.1f} s ago, chunks {a['chunks']} "
                     f"({float(a['chunks_per_second']):.1f}/s), "
                     f"last_version {a['last_version']}, lag {a['lag']}, "
                     f"dropped {a['dropped_chunks']}")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(
        prog="dehp_status.py", description="Show a running dehp-learner's status (GetStatus).",
        epilog="exit status: 0 ok, 2 learner unreachable (or bad usage), 1 other errors")
    p.add_argument("--learner", default="localhost:50051", help="learner address, HOST:PORT")
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    p.add_argument("--watch", type=float, metavar="SECONDS", help="repeat every SECONDS")
    p.add_argument("--count", type=int, metavar="N", help="with --watch: stop after N polls")
    p.add_argument("--timeout", type=float, default=5.0, metavar="SECONDS",
                   help="deadline of one call (default 5)")
    p.add_argument("--token_file", metavar="PATH", help="bearer token file (contents stripped)")
    # The flag names of `dehp status` (--tls_*), and the short ones of earlier releases.
    p.add_argument("--tls_ca", "--ca", dest="ca", metavar="PEM",
                   help="TLS: CA bundle for the learner's certificate")
    p.add_argument("--tls_cert", "--cert", dest="cert", metavar="PEM",
                   help="TLS: client certificate (with --tls_key)")
    p.add_argument("--tls_key", "--key", dest="key", metavar="PEM",
                   help="TLS: client private key (with --tls_cert)")
    p.add_argument("--tls_server_name", "--server_name", dest="server_name", metavar="NAME",
                   help="TLS: expected certificate host name")
    p.add_argument("--proto_root", metavar="DIR",
                   help="directory holding dehp/v1/*.proto (default: this repository's proto/)")
    args = p.parse_args(argv)
    if args.watch is not None and args.watch <= 0:
        p.error("--watch needs a positive number of seconds")
    if args.count is not None and (args.watch is None or args.count < 1):
        p.error("--count needs --watch and N >= 1")

    def err(e):
        print(f"dehp_status: {e}", file=sys.stderr, flush=True)
        return 2 if e.unreachable else 1

    try:  # local problems (missing modules, token, PEM files, stubs) fail at once
        load_stubs(args.proto_root)
        token = read_token(args.token_file) if args.token_file else None
        channel = make_channel(args.learner, ca=args.ca, cert=args.cert, key=args.key,
                               server_name=args.server_name)
    except StatusError as e:
        return err(e)
    rc, polls = 0, 0
    try:
        while True:
            polls += 1
            try:
                s = get_status(args.learner, token=token, timeout=args.timeout, channel=channel)
                rc = 0
                if args.json:
                    print(json.dumps(s), flush=True)
                else:
                    if args.watch is not None:
                        print(f"--- {time.strftime('%Y-%m-%d %H:%M:%S')}")
                    print(format_status(s, args.learner), flush=True)
            except StatusError as e:
                rc = err(e)
            if args.watch is None or (args.count is not None and polls >= args.count):
                return rc
            time.sleep(args.watch)
    except KeyboardInterrupt:
        return 0 if args.watch is not None else 130
    except BrokenPipeError:  # e.g. piped into head
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return rc
    finally:
        channel.close()


if __name__ == "__main__":
    sys.exit(main())
