#!/usr/bin/env bash
# Build the Docker image and test it inside containers, on a machine that reaches no image registry
# and no PyTorch index, only the package registries (Debian's, PyPI):
#   1. tools   install docker.io and debootstrap (apt-get) if missing
#   2. engine  use a running Docker engine, else start one (and stop it at exit, by its PID)
#   3. base    a Debian image with python3, from Debian's own packages (debootstrap + docker import)
#   4. wheels  a wheelhouse of the pinned dependencies (torch's CPU build included)
#   5. build   the Dockerfile, offline (--network none), from that base and wheelhouse
#   6. run     `bcirl --help`; a small learn-reward against a mounted host registry
#   7. tests   the default test suite inside a container of the image, its results checked against
#              the host's (.ci/results.py: every test that passed there passes here, but for the
#              known ones in .ci/known-skips.txt; $BCIRL_CI_HOST_JUNIT, which .ci/run sets)
# Run as root (apt-get, dockerd, debootstrap need it), e.g. `bash .ci/docker.sh`; `.ci/run` calls it.
# The base image and the wheelhouse are cached under $BCIRL_CI_CACHE (default /var/cache/bcirl-ci),
# and so are the engine's images and layers when this script starts the engine.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
REPO=$PWD

CACHE=${BCIRL_CI_CACHE:-/var/cache/bcirl-ci}
IMAGE=${BCIRL_CI_IMAGE:-bcirl:ci}
TEST_IMAGE=${IMAGE%%:*}-test:ci
# The main job at a small budget: the point-mass preset's reward learning, cut to this many env steps.
SMOKE_STEPS=${BCIRL_CI_SMOKE_STEPS:-2000}
# Any docker client on PATH will do (a newer one negotiates the engine's API version down).
# The legacy builder: it needs no buildx plugin and no frontend image from a registry.
export DOCKER_BUILDKIT=0

RUN_DIR=$(mktemp -d /tmp/bcirl-docker.XXXXXX)
DAEMON_PID=
cleanup() {
    local status=$?
    rm -rf "$REPO/.ci-wheelhouse"
    if [ -n "$DAEMON_PID" ]; then
        echo "docker: stopping the engine this script started (pid $DAEMON_PID)"
        kill -TERM "$DAEMON_PID" 2>/dev/null || true
        for _ in $(seq 60); do kill -0 "$DAEMON_PID" 2>/dev/null || break; sleep 0.5; done
        if kill -0 "$DAEMON_PID" 2>/dev/null; then
            echo "docker: the engine did not stop in 30 s; killing it" >&2
            kill -KILL "$DAEMON_PID" 2>/dev/null || true
        fi
        # dockerd stops the containerd it started; should it have died first, stop that one too.
        local containerd_pid
        containerd_pid=$(cat "$RUN_DIR/exec/containerd/containerd.pid" 2>/dev/null || true)
        if [ -n "$containerd_pid" ] && kill -0 "$containerd_pid" 2>/dev/null; then
            kill -TERM "$containerd_pid" 2>/dev/null || true
        fi
    fi
    rm -rf "$RUN_DIR"
    exit "$status"
}
trap cleanup EXIT
# A signal ends the script through the EXIT trap above, so the engine is stopped then too.
trap 'exit 130' INT
trap 'exit 143' TERM

phase_start=0
phase() { phase_name=$1; phase_start=$(date +%s%N); echo "docker: == $phase_name"; }
phase_done() {  # the phase's wall time, to a tenth of a second
    local tenths=$((($(date +%s%N) - phase_start) / 100000000))
    printf 'docker: phase %-7s %6d.%d s\n' "$phase_name" $((tenths / 10)) $((tenths % 10))
}
die() { echo "docker: $*" >&2; exit 1; }

# The Python the Dockerfile's default base has (python:3.11-slim -> 3.11), and the Debian release
# whose python3 is that version: the base image made here stands in for the public one.
PYVER=$(sed -n 's/^ARG BASE_IMAGE=python:\([0-9]*\.[0-9]*\).*/\1/p' Dockerfile)
case "$PYVER" in
    3.9) RELEASE=bullseye ;;
    3.11) RELEASE=bookworm ;;
    3.13) RELEASE=trixie ;;
    *) die "Dockerfile: no Debian release known whose python3 is '$PYVER' (ARG BASE_IMAGE=python:X.Y-slim)" ;;
esac
BASE_IMAGE=bcirl-ci/debian-python:$RELEASE

phase tools
apt_updated=0
need_pkg() {  # need_pkg COMMAND PACKAGE: install PACKAGE from Debian if COMMAND is missing
    command -v "$1" >/dev/null && return 0
    if [ "$apt_updated" = 0 ]; then apt-get update -qq; apt_updated=1; fi
    echo "docker: apt-get install $2"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$2" >/dev/null
}
# docker.io: the engine (dockerd, containerd, runc) and a client; not needed where an engine runs.
docker info >/dev/null 2>&1 || need_pkg dockerd docker.io
need_pkg docker docker.io
need_pkg debootstrap debootstrap
phase_done

phase engine
if docker info >/dev/null 2>&1; then
    echo "docker: using the running engine"
else
    mkdir -p "$CACHE/docker"
    # --data-root in the cache: images and build layers survive between runs on this machine.
    # --exec-root, --pidfile, -H: private paths, so that nothing clashes with a system engine.
    # --bridge=none --iptables=false --ip-forward=false: no docker0 bridge, no iptables rules, no
    #   sysctl change on a machine shared with others; every container here runs with --network none.
    # The storage driver is dockerd's own choice (overlay2 on ext4 here; vfs where overlay2 cannot
    # work, e.g. on overlayfs); BCIRL_CI_STORAGE_DRIVER forces one.
    dockerd --data-root "$CACHE/docker" --exec-root "$RUN_DIR/exec" --pidfile "$RUN_DIR/dockerd.pid" \
        -H "unix://$RUN_DIR/docker.sock" --bridge=none --iptables=false --ip-forward=false \
        ${BCIRL_CI_STORAGE_DRIVER:+--storage-driver="$BCIRL_CI_STORAGE_DRIVER"} \
        >"$RUN_DIR/dockerd.log" 2>&1 &
    DAEMON_PID=$!
    export DOCKER_HOST="unix://$RUN_DIR/docker.sock"
    for _ in $(seq 120); do
        docker info >/dev/null 2>&1 && break
        kill -0 "$DAEMON_PID" 2>/dev/null || { tail -20 "$RUN_DIR/dockerd.log" >&2; die "dockerd exited"; }
        sleep 0.5
    done
    docker info >/dev/null 2>&1 || { tail -20 "$RUN_DIR/dockerd.log" >&2; die "dockerd did not answer in 60 s"; }
    echo "docker: started dockerd (pid $DAEMON_PID)"
fi
docker info --format 'docker: engine {{.ServerVersion}}, storage {{.Driver}}, cgroup {{.CgroupDriver}} v{{.CgroupVersion}}'
phase_done

phase base
# The apt mirror this machine itself uses for $RELEASE, read from its sources (one-line or deb822).
mirror() {
    python3 - "$RELEASE" <<'EOF'
import glob, re, sys
release = sys.argv[1]
entries = []  # (types, uris, suites, components)
for path in ["/etc/apt/sources.list"] + sorted(glob.glob("/etc/apt/sources.list.d/*.list")):
    try:
        lines = open(path).read().splitlines()
    except OSError:
        continue
    for line in lines:
        words = re.sub(r"\[[^]]*\]", " ", line.split("#")[0]).split()  # drop [options]
        if len(words) >= 4:
            entries.append(([words[0]], [words[1]], [words[2]], words[3:]))
for path in sorted(glob.glob("/etc/apt/sources.list.d/*.sources")):
    for para in open(path).read().split("\n\n"):
        fields = {}
        for line in para.splitlines():
            if ":" in line and not line.startswith(("#", " ")):
                key, _, value = line.partition(":")
                fields[key.strip().lower()] = value.split()
        entries.append(tuple(fields.get(k, []) for k in ("types", "uris", "suites", "components")))
for types, uris, suites, components in entries:
    if "deb" in types and release in suites and "main" in components and uris:
        print(uris[0])
        break
else:
    sys.exit(f"no apt source on this machine serves '{release} main'")
EOF
}
if docker image inspect "$BASE_IMAGE" >/dev/null 2>&1; then
    echo "docker: base image $BASE_IMAGE is there"
else
    tarball=$CACHE/base/$RELEASE.tar
    if [ ! -f "$tarball" ]; then
        url=$(mirror)
        echo "docker: debootstrap $RELEASE from $url"
        mkdir -p "$CACHE/base"
        rootfs=$CACHE/base/$RELEASE.rootfs
        rm -rf "$rootfs"
        # minbase: apt, dpkg, passwd (useradd) and the shell; python3-venv brings ensurepip's wheels.
        debootstrap --variant=minbase --include=python3,python3-venv "$RELEASE" "$rootfs" "$url" \
            >"$RUN_DIR/debootstrap.log" 2>&1 || { tail -20 "$RUN_DIR/debootstrap.log" >&2; die "debootstrap failed"; }
        rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
        tar -C "$rootfs" -cf "$tarball.part" . && mv "$tarball.part" "$tarball"
        rm -rf "$rootfs"
    fi
    docker import -c 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
        -c 'CMD ["/bin/bash"]' "$tarball" "$BASE_IMAGE" >/dev/null
fi
base_py=$(docker run --rm --network none "$BASE_IMAGE" python3 -c 'import sys; print("%d.%d" % sys.version_info[:2])')
[ "$base_py" = "$PYVER" ] || die "$BASE_IMAGE has Python $base_py, the Dockerfile's base has $PYVER"
echo "docker: base image $BASE_IMAGE (Debian $RELEASE, Python $base_py)"
phase_done

phase wheels
# The wheelhouse is made with this machine's pip (its index settings: here torch's CPU build comes
# from the local disk), for the image's Python, so the two Pythons must agree.
host_py=$(python3 -c 'import sys; print("%d.%d" % sys.version_info[:2])')
[ "$host_py" = "$PYVER" ] || die "python3 here is $host_py; the wheelhouse must be made by Python $PYVER"
python3 - >"$RUN_DIR/requirements.txt" <<'EOF'
import tomllib
project = tomllib.load(open("pyproject.toml", "rb"))["project"]
print(*project["dependencies"], "setuptools>=68", sep="\n")
EOF
python3 -c 'import tomllib; print(*tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]["test"], sep="\n")' \
    >"$RUN_DIR/requirements-test.txt"
# Refilled only when the requirements (or the Python) change; `rm -r` the folder to refresh it.
key=$( (echo "$host_py $(uname -m)"; cat "$RUN_DIR/requirements.txt" "$RUN_DIR/requirements-test.txt") | sha256sum | cut -c1-16)
WHEELS=$CACHE/wheels/$key
if [ -f "$WHEELS/complete" ]; then
    echo "docker: wheelhouse $WHEELS is there"
else
    rm -rf "$WHEELS.part"
    # torch first and pinned, so that no other requirement can pull a CUDA build.
    python3 -m pip wheel --wheel-dir "$WHEELS.part/app" torch==2.13.0 -r "$RUN_DIR/requirements.txt" \
        >"$RUN_DIR/pip.log" 2>&1 || { tail -20 "$RUN_DIR/pip.log" >&2; die "pip wheel failed"; }
    python3 -m pip wheel --wheel-dir "$WHEELS.part/test" -r "$RUN_DIR/requirements-test.txt" \
        >>"$RUN_DIR/pip.log" 2>&1 || { tail -20 "$RUN_DIR/pip.log" >&2; die "pip wheel failed"; }
    touch "$WHEELS.part/complete"
    rm -rf "$WHEELS" && mv "$WHEELS.part" "$WHEELS"
fi
find "$CACHE/wheels" -mindepth 1 -maxdepth 1 ! -name "$key" -exec rm -rf {} +
echo "docker: wheelhouse of $(ls "$WHEELS/app" | wc -l) + $(ls "$WHEELS/test" | wc -l) wheels, $(du -sh "$WHEELS" | cut -f1)"
phase_done

phase build
# The wheels enter the build context as a folder of it (hard links where the file system allows).
rm -rf "$REPO/.ci-wheelhouse"
cp -al "$WHEELS/app" "$REPO/.ci-wheelhouse" 2>/dev/null || cp -a "$WHEELS/app" "$REPO/.ci-wheelhouse"
# --network none: the build reaches no network at all, as on a closed one. The deps stage is
# tagged too, so that pruning old images below keeps it as the next run's build cache.
for target in deps ""; do
    docker build --network none --build-arg BASE_IMAGE="$BASE_IMAGE" --build-arg WHEELS=.ci-wheelhouse \
        ${target:+--target "$target"} -t "$IMAGE${target:+-$target}" . >>"$RUN_DIR/build.log" 2>&1 \
        || { tail -40 "$RUN_DIR/build.log" >&2; die "docker build failed"; }
done
rm -rf "$REPO/.ci-wheelhouse"
# The test image: the image above, plus pytest, the tests and what they read from the repository.
ctx=$RUN_DIR/test-context
mkdir -p "$ctx"
mkdir -p "$ctx/.ci" "$ctx/docs"
cp -a tests pyproject.toml README.md Dockerfile demos "$ctx/"
cp -a .ci/test.Dockerfile .ci/results.py .ci/known-skips.txt .ci/run .ci/docker.sh "$ctx/.ci/"
cp -a docs/docker.md "$ctx/docs/"
cp -al "$WHEELS/test" "$ctx/wheels" 2>/dev/null || cp -a "$WHEELS/test" "$ctx/wheels"
docker build --network none --build-arg IMAGE="$IMAGE" -f "$ctx/.ci/test.Dockerfile" -t "$TEST_IMAGE" "$ctx" \
    >"$RUN_DIR/build-test.log" 2>&1 || { tail -40 "$RUN_DIR/build-test.log" >&2; die "docker build of the test image failed"; }
docker image ls "$IMAGE" --format 'docker: built {{.Repository}}:{{.Tag}} ({{.Size}})'
phase_done

phase run
help=$(docker run --rm --network none "$IMAGE" --help)
for cmd in collect-demos learn-reward transfer report; do
    grep -q "$cmd" <<<"$help" || die "bcirl --help in the image lists no '$cmd'"
done
echo "docker: bcirl --help lists collect-demos, learn-reward, transfer, report"
# A host folder as the registry, owned by an unprivileged uid that the image does not know (the
# image's own user is 1000): whoever runs the container with --user owns what it writes.
uid=$(id -u)
[ "$uid" = 0 ] && uid=4242
registry=$RUN_DIR/registry
mkdir -p "$registry"
chown "$uid:$uid" "$registry"
out=$(docker run --rm --network none --user "$uid:$uid" -v "$registry:/bcirl/rewards" "$IMAGE" \
    learn-reward --env pointmass --method bcirl --steps "$SMOKE_STEPS" --json 2>"$RUN_DIR/learn.log") \
    || { tail -20 "$RUN_DIR/learn.log" >&2; die "learn-reward in the image failed"; }
echo "docker: learn-reward printed $out"
rid=$(python3 -c 'import json, sys; print(json.loads(sys.argv[1])["id"])' "$out")
listing=$(docker run --rm --network none --user "$uid:$uid" -v "$registry:/bcirl/rewards" "$IMAGE" rewards list)
grep -q "$rid" <<<"$listing" || die "rewards list in a new container does not show $rid"
[ -n "$(find "$registry" -mindepth 2 -type f | head -1)" ] || die "no artefact file under the host registry"
foreign=$(find "$registry" ! -uid "$uid" | head -5)
[ -z "$foreign" ] || die "files in the host registry not owned by uid $uid: $foreign"
echo "docker: $rid is in the host registry, $(find "$registry" -type f | wc -l) files, all owned by uid $uid"
phase_done

phase tests
# pytest's JUnit XML comes out through a mounted folder that the image's user may write.
results=$RUN_DIR/results
mkdir -p "$results" && chmod 0777 "$results"
status=0
docker run --rm --network none -v "$results:/results" "$TEST_IMAGE" --junitxml=/results/image.xml || status=$?
[ "$status" != 5 ] || die "pytest in the image collected no tests"
[ "$status" = 0 ] || die "pytest in the image failed (exit $status)"
[ -s "$results/image.xml" ] || die "pytest in the image wrote no results"
# A skip the host does not have (a missing extra, an empty parameter set) fails here unless listed.
compare=(python3 .ci/results.py compare --image "$results/image.xml" --known .ci/known-skips.txt)
if [ -n "${BCIRL_CI_HOST_JUNIT:-}" ]; then
    compare+=(--host "$BCIRL_CI_HOST_JUNIT")
fi
"${compare[@]}" || die "fewer tests pass in the image than on the host (see above; known ones: .ci/known-skips.txt)"
phase_done

if [ -n "$DAEMON_PID" ]; then
    # Only the images of this run (and the base) stay in the cache: older builds' layers are dropped.
    docker image prune -f >/dev/null
    echo "docker: the engine's cache holds $(du -sh "$CACHE/docker" 2>/dev/null | cut -f1)"
fi
