# Showlab's course server and its grading workers: one image, two commands
# (`showlab serve`, `showlab worker`); docker-compose.yml runs both. See docs/workers.md.
FROM python:3.11-slim

# bubblewrap: the grader's sandbox (docs/runner.md); prlimit (util-linux) and useradd
# (passwd) come with the base image
RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends bubblewrap \
    && rm -rf /var/lib/apt/lists/* \
    # the sandbox runs scripts with /usr/bin/python3.11 (inside it only /usr is visible, and
    # this image's interpreter lives in /usr/local)
    && ln -s /usr/local/bin/python3.11 /usr/bin/python3.11

WORKDIR /opt/showlab
COPY pyproject.toml README.md ./
COPY client_api client_api
COPY planner planner
COPY server server
COPY assignments assignments
# editable, so the assignment folders stay at /opt/showlab/assignments (the default of
# SHOWLAB_ASSIGNMENTS_DIR) and the simulator's kernels are compiled once, here, beside it
RUN pip install --no-cache-dir -e ".[server]" && python -m server.sim.kernels

ENV SHOWLAB_DATA_DIR=/var/lib/showlab \
    PYTHONUNBUFFERED=1
VOLUME /var/lib/showlab
EXPOSE 8000
CMD ["showlab", "serve", "--host", "0.0.0.0", "--port", "8000"]
