# bcirl: learn reward functions from demonstrations (BC-IRL and baselines), CPU only.
#   docker build -t bcirl .
#   docker run --rm -v "$PWD/rewards:/work/rewards" bcirl learn-reward --env pointmass
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    BCIRL_HOME=/work/rewards

# CPU-only torch first, from the PyTorch CPU index: the default index would pull multi-GB CUDA wheels.
RUN pip install --no-cache-dir --index-url https://download.pytorch.org/whl/cpu torch==2.13.0

# The project itself; its other dependencies come from pyproject.toml (torch is already satisfied).
WORKDIR /opt/bcirl
COPY pyproject.toml README.md ./
COPY bcirl_cli/ bcirl_cli/
RUN pip install --no-cache-dir . \
    && useradd --create-home --uid 1000 bcirl \
    && mkdir -p /work/rewards \
    && chown -R bcirl:bcirl /work

WORKDIR /work
COPY --chown=1000:1000 demos/ demos/

# the bcirl user created above
USER 1000:1000
ENTRYPOINT ["bcirl"]
CMD ["--help"]
