# Container engine plumbing for scripts/container-test.sh, sourced, not run. Picks Docker when an
# engine answers, else podman configured for a machine with no Docker engine and no registry
# (../shared notes: runc, cgroupfs, host network, file events, nofile within the hard limit), and
# makes the Debian base images docker/Dockerfile names when they cannot be pulled: debootstrap
# from the Debian mirror, imported, cached in $A3P_CONTAINER_CACHE between runs.
#
# Sets: engine (docker|podman), CE (the command, an array), cache.

cache="${A3P_CONTAINER_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/a3p-containers}"

ce_log() { printf 'container-test: %s\n' "$*" >&2; }

# Runs a command as root: itself when it is root, else through sudo.
ce_sudo() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

# Secrets as docs/ops.md makes them: the user's, readable by group 10433 (the containers' users
# are in it), by no one else.
ce_secret_perms() { ce_sudo chgrp 10433 "$@" && chmod 640 "$@"; }

# Debian packages podman needs here; installed when missing (as setup.sh does for the build).
ce_install_podman() {
  local want=(podman buildah debootstrap fuse-overlayfs slirp4netns uidmap runc
    docker-compose curl openssl python3-yaml)
  local missing=() p
  for p in "${want[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  ce_log "installing ${missing[*]}"
  local sudo=()
  [ "$(id -u)" -eq 0 ] || sudo=(sudo)
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
}

# podman's own configuration, written under the cache instead of /etc: storage kept between runs
# (base images and build layers are the cache), runc (crun refuses hybrid cgroups), no systemd.
ce_configure_podman() {
  mkdir -p "$cache/conf" "$cache/storage" "$cache/run"
  cat > "$cache/conf/storage.conf" <<EOF
[storage]
driver = "overlay"
graphroot = "$cache/storage"
runroot = "$cache/run"
EOF
  # At most the hard limits this process has (without CAP_SYS_RESOURCE, higher fail setrlimit).
  local nofile nproc
  nofile="$(ulimit -Hn)"
  nproc="$(ulimit -Hu)"
  # (seen: nproc at the host's 96352 refused, 32768 taken)
  { [ "$nofile" = unlimited ] || [ "$nofile" -gt 20000 ]; } && nofile=20000
  { [ "$nproc" = unlimited ] || [ "$nproc" -gt 32768 ]; } && nproc=32768
  cat > "$cache/conf/containers.conf" <<EOF
[containers]
default_ulimits = ["nofile=$nofile:$nofile", "nproc=$nproc:$nproc"]
netns = "host"
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
EOF
  export CONTAINERS_CONF="$cache/conf/containers.conf"
  export CONTAINERS_STORAGE_CONF="$cache/conf/storage.conf"
}

# With podman: a folder holding `docker` (scripts/docker_on_podman.py, the translation of Docker
# commands for this machine) and, for root without sudo, `sudo` (runs the command itself), put
# first on PATH, so that commands written for Docker run as written. Its state goes in $1/state.
ce_docker_shim() {
  local dir="$1"
  mkdir -p "$dir/bin" "$dir/state"
  local here
  here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
  printf '#!/bin/sh\nexec python3 %q "$@"\n' "$here/docker_on_podman.py" > "$dir/bin/docker"
  chmod 755 "$dir/bin/docker"
  if ! command -v sudo >/dev/null 2>&1 && [ "$(id -u)" -eq 0 ]; then
    printf '#!/bin/sh\nexec "$@"\n' > "$dir/bin/sudo"
    chmod 755 "$dir/bin/sudo"
  fi
  export PATH="$dir/bin:$PATH" A3P_SHIM_STATE="$dir/state"
}

ce_pick_engine() {
  if command -v docker >/dev/null 2>&1 && docker info >/dev/null 2>&1; then
    engine=docker
    CE=(docker)
  else
    engine=podman
    ce_install_podman
    ce_configure_podman
    CE=(podman)
  fi
  ce_log "engine: $engine ($("${CE[@]}" --version))"
}

# The image `ref` (debian:TAG or debian:TAG-slim) present, pulled, or made from a debootstrapped
# bookworm rootfs (the slim one: the same rootfs with the official slim image's dpkg and apt
# settings, so docs, man pages and locales are left out and apt lists are not kept).
ce_base_image() {
  local ref="$1"
  "${CE[@]}" image exists "$ref" 2>/dev/null && return 0
  if [ "$engine" = docker ] && docker image inspect "$ref" >/dev/null 2>&1; then return 0; fi
  if timeout 60 "${CE[@]}" pull -q "$ref" >/dev/null 2>&1; then return 0; fi
  local rootfs="$cache/bookworm-rootfs.tar"
  if [ ! -s "$rootfs" ]; then
    ce_log "no registry: debootstrapping Debian bookworm (about 2 minutes, cached in $cache)"
    local dir
    dir="$(mktemp -d "$cache/rootfs.XXXXXX")"
    debootstrap --variant=minbase bookworm "$dir" http://deb.debian.org/debian >/dev/null
    rm -f "$dir/etc/apt/sources.list"
    mkdir -p "$dir/etc/apt/sources.list.d"
    cat > "$dir/etc/apt/sources.list.d/debian.sources" <<'EOF'
Types: deb
URIs: http://deb.debian.org/debian
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: http://deb.debian.org/debian-security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
    rm -rf "$dir/var/cache/apt/archives/"*.deb "$dir/var/lib/apt/lists/"*
    tar -C "$dir" -cf "$rootfs.part" .
    mv "$rootfs.part" "$rootfs"
    rm -rf "$dir"
  fi
  if [[ "$ref" == *-slim ]]; then
    local dir
    dir="$(mktemp -d "$cache/slim.XXXXXX")"
    tar -C "$dir" -xf "$rootfs"
    # The official slim image's settings: no docs, man pages or locales; apt keeps no lists.
    cat > "$dir/etc/dpkg/dpkg.cfg.d/docker" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/linda/*
EOF
    cat > "$dir/etc/apt/apt.conf.d/docker-clean" <<'EOF'
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
Dir::Cache::pkgcache "";
Dir::Cache::srcpkgcache "";
EOF
    echo 'Acquire::GzipIndexes "true";' > "$dir/etc/apt/apt.conf.d/docker-gzip-indexes"
    echo 'APT::Install-Recommends "false";' > "$dir/etc/apt/apt.conf.d/docker-no-recommends"
    rm -rf "$dir/usr/share/doc/"* "$dir/usr/share/man/"* "$dir/usr/share/info/"* \
      "$dir/usr/share/locale/"*
    tar -C "$dir" -c . | "${CE[@]}" import --change 'CMD ["bash"]' - "$ref" >/dev/null
    rm -rf "$dir"
  else
    "${CE[@]}" import --change 'CMD ["bash"]' "$rootfs" "$ref" >/dev/null
  fi
  ce_log "made $ref from the debootstrapped rootfs"
}
