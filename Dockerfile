# bcirl: learn reward functions from demonstrations (BC-IRL and baselines), CPU only.
#   docker build -t bcirl .
#   docker run --rm --user "$(id -u):$(id -g)" -v "$PWD/rewards:/bcirl/rewards" bcirl learn-reward --env pointmass
# On a network that reaches no image registry or PyTorch index, supply both (README, "Docker"):
#   docker build --build-arg BASE_IMAGE=my/debian-python:bookworm --build-arg WHEELS=wheels -t bcirl .
# BASE_IMAGE: any Debian-like image with python3 (3.11 or newer: tomllib reads pyproject.toml) and
# its venv module.
ARG BASE_IMAGE=python:3.11-slim

# Stage 1: the dependencies in a venv, so that the wheels copied in never reach the final image.
FROM ${BASE_IMAGE} AS deps
# WHEELS: a folder of the build context holding every wheel the dependencies need (torch's CPU
# build, setuptools among them); when set, pip installs from it alone (--no-index).
ARG WHEELS=
# TORCH_INDEX: where the CPU build of torch comes from when WHEELS is unset (the default index would
# pull multi-GB CUDA wheels).
ARG TORCH_INDEX=https://download.pytorch.org/whl/cpu
ENV PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /tmp/deps
COPY pyproject.toml ./
# With WHEELS unset this copies pyproject.toml alone, so the instruction always has a source.
COPY ${WHEELS:-pyproject.toml} /tmp/wheels/
# The dependency list is read from pyproject.toml, so this layer is rebuilt only when it changes.
RUN python3 -c 'import tomllib; print(*tomllib.load(open("pyproject.toml", "rb"))["project"]["dependencies"], sep="\n")' \
        > requirements.txt \
    && python3 -m venv /opt/venv \
    && if [ -n "$WHEELS" ]; then \
        /opt/venv/bin/pip install --no-index --find-links /tmp/wheels -r requirements.txt "setuptools>=68"; \
    else \
        /opt/venv/bin/pip install --index-url "$TORCH_INDEX" torch==2.13.0 \
        && /opt/venv/bin/pip install -r requirements.txt "setuptools>=68"; \
    fi

# Stage 2: the image users run.
FROM ${BASE_IMAGE}
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PATH=/opt/venv/bin:$PATH \
    BCIRL_HOME=/bcirl/rewards
COPY --from=deps /opt/venv /opt/venv

# The project itself; its dependencies (and setuptools for the build) are already in the venv. The
# shipped demos and study registries are package data (pyproject.toml maps the two folders in).
WORKDIR /opt/bcirl
COPY pyproject.toml README.md ./
COPY bcirl_cli/ bcirl_cli/
COPY demos/ demos/
COPY rewards/study/ rewards/study/
RUN pip install --no-deps --no-build-isolation . \
    && useradd --create-home --uid 1000 bcirl \
    && mkdir -p /bcirl/rewards \
    && chown -R bcirl:bcirl /bcirl

WORKDIR /bcirl
# The registry: mount a host folder here to keep the learned rewards.
VOLUME ["/bcirl/rewards"]

# the bcirl user created above
USER 1000:1000
ENTRYPOINT ["bcirl"]
CMD ["--help"]
