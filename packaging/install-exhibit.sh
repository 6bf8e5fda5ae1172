#!/usr/bin/env bash
# Install vcreature as an unattended exhibit on Debian/Ubuntu (see packaging/README-exhibit.md).
#
#   sudo packaging/install-exhibit.sh [--dry-run] [--user kiosk] [--pin-hash HASH] [--no-autologin]
#
# Creates (or reuses) the kiosk user, copies the app into ~kiosk/vcreature, builds its venv from
# requirements.lock, installs the udev rule for the 3D mice, the systemd user unit, an XDG
# autostart entry and display-manager autologin.  Idempotent: a second run changes nothing that
# is already right, and never overwrites the site's ~kiosk/.config/vcreature/kiosk.toml (except
# its pin_hash line, when --pin-hash is given).  --dry-run prints what it would do and changes nothing.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
KIOSK_USER="kiosk"
DRY_RUN=0
AUTOLOGIN=1
PIN_HASH=""

usage() { sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; }

while [[ $# -gt 0 ]]; do
  case "$1" in
    --dry-run) DRY_RUN=1 ;;
    --user) KIOSK_USER="${2:?--user needs a name}"; shift ;;
    --pin-hash) PIN_HASH="${2:?--pin-hash needs a hash from: vcreature kiosk-pin}"; shift ;;
    --no-autologin) AUTOLOGIN=0 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "install-exhibit: unknown option $1" >&2; usage >&2; exit 2 ;;
  esac
  shift
done

if [[ -n "$PIN_HASH" && ! "$PIN_HASH" =~ ^pbkdf2_sha256\$[0-9]+\$[0-9a-f]+\$[0-9a-f]{64}$ ]]; then
  echo "install-exhibit: --pin-hash must come from 'vcreature kiosk-pin'" >&2; exit 2
fi
if [[ ! "$KIOSK_USER" =~ ^[a-z_][a-z0-9_-]*$ ]]; then
  echo "install-exhibit: bad user name $KIOSK_USER" >&2; exit 2
fi
if [[ $DRY_RUN -eq 0 && $EUID -ne 0 ]]; then
  echo "install-exhibit: run as root (sudo), or with --dry-run to see what it would do" >&2; exit 1
fi
if [[ ! -f /etc/debian_version ]]; then
  echo "install-exhibit: this script is for Debian/Ubuntu" >&2
  [[ $DRY_RUN -eq 1 ]] || exit 1
fi

say() { echo "install-exhibit: $*"; }
run() {  # run a command, or print it in a dry run
  if [[ $DRY_RUN -eq 1 ]]; then echo "+ $*"; else "$@"; fi
}
as_kiosk() { run runuser -u "$KIOSK_USER" -- "$@"; }
put() {  # put DEST MODE OWNER < content: write a file only when its content differs
  local dest="$1" mode="$2" owner="$3" tmp
  tmp="$(mktemp)"
  cat >"$tmp"
  if [[ -f "$dest" ]] && cmp -s "$tmp" "$dest"; then
    say "unchanged $dest"
  elif [[ $DRY_RUN -eq 1 ]]; then
    echo "+ write $dest (mode $mode, owner $owner):"; sed 's/^/    | /' "$tmp"
  else
    install -D -m "$mode" -o "${owner%%:*}" -g "${owner##*:}" "$tmp" "$dest"
    say "wrote $dest"
  fi
  rm -f "$tmp"
}

HOME_DIR="$(getent passwd "$KIOSK_USER" | cut -d: -f6 || true)"
HOME_DIR="${HOME_DIR:-/home/$KIOSK_USER}"
APP="$HOME_DIR/vcreature"
CONF="$HOME_DIR/.config"
OWNER="$KIOSK_USER:$KIOSK_USER"

# 1. System packages: Python with venv, OpenGL/EGL for moderngl and glfw, rsync for the copy.
PKGS=(python3 python3-venv python3-pip libgl1 libegl1 rsync)
missing=()
for p in "${PKGS[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [[ ${#missing[@]} -gt 0 ]]; then
  run apt-get update
  run apt-get install -y --no-install-recommends "${missing[@]}"
else
  say "packages present: ${PKGS[*]}"
fi

# 2. The kiosk user: a normal desktop account with no sudo and no password login.
if id -u "$KIOSK_USER" >/dev/null 2>&1; then
  say "user $KIOSK_USER exists"
else
  run useradd --create-home --shell /bin/bash --comment "vcreature exhibit" "$KIOSK_USER"
  run passwd --lock "$KIOSK_USER"
fi

# 3. The app and its venv, pinned by requirements.lock (the same as `make` builds).
run install -d -o "$KIOSK_USER" -g "$KIOSK_USER" "$APP"
run rsync -a --delete --chown="$OWNER" --exclude .git --exclude .venv --exclude '__pycache__' \
    --exclude '.pytest_cache' --exclude '.ruff_cache' "$REPO/" "$APP/"
if [[ -x "$APP/.venv/bin/python" ]]; then
  say "venv exists: $APP/.venv"
else
  as_kiosk python3 -m venv "$APP/.venv"
fi
as_kiosk "$APP/.venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$APP/requirements.lock"
as_kiosk "$APP/.venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps -e "$APP"

# 4. udev: the seat's user may open the 3D mice (hidraw) without root.
RULE=/etc/udev/rules.d/70-vcreature-hid.rules
if [[ -f "$RULE" ]] && cmp -s "$REPO/packaging/udev/70-vcreature-hid.rules" "$RULE"; then
  say "unchanged $RULE"
else
  run install -D -m 0644 "$REPO/packaging/udev/70-vcreature-hid.rules" "$RULE"
  if command -v udevadm >/dev/null 2>&1; then
    run udevadm control --reload-rules
    run udevadm trigger --subsystem-match=hidraw
  else
    say "udevadm not found: the rule applies from the next boot"
  fi
fi

# 5. Site kiosk settings: created once, then the site's own (only pin_hash is ever updated).
SITE="$CONF/vcreature/kiosk.toml"
if [[ ! -f "$SITE" ]]; then
  put "$SITE" 0600 "$OWNER" <<TOML
# This exhibit's kiosk settings, laid over $APP/config/kiosk.toml (see there for every key).
[operator]
pin_hash = "$PIN_HASH"   # make one with: $APP/.venv/bin/vcreature kiosk-pin
TOML
elif [[ -n "$PIN_HASH" ]]; then
  if grep -qF "pin_hash = \"$PIN_HASH\"" "$SITE"; then
    say "pin_hash already set in $SITE"
  elif grep -q '^pin_hash *=' "$SITE"; then
    run sed -i "s|^pin_hash *=.*|pin_hash = \"$PIN_HASH\"|" "$SITE"
  else
    say "add pin_hash = \"$PIN_HASH\" under [operator] in $SITE by hand"
  fi
else
  say "keeping $SITE"
fi

# 6. The systemd user unit, enabled for the graphical session (a symlink: no user manager needed now).
put "$CONF/systemd/user/vcreature-kiosk.service" 0644 "$OWNER" \
  < <(sed "s|%h/vcreature|$APP|g" "$REPO/packaging/systemd/vcreature-kiosk.service")
WANTS="$CONF/systemd/user/graphical-session.target.wants"
if [[ "$(readlink "$WANTS/vcreature-kiosk.service" 2>/dev/null)" == "../vcreature-kiosk.service" ]]; then
  say "unit already enabled"
else
  run install -d -o "$KIOSK_USER" -g "$KIOSK_USER" "$WANTS"
  run ln -sfn ../vcreature-kiosk.service "$WANTS/vcreature-kiosk.service"
  run chown -h "$OWNER" "$WANTS/vcreature-kiosk.service"
fi

# 7. Autostart on login: screen blanking off, session environment into the user manager, start the unit.
put "$CONF/autostart/vcreature-kiosk.desktop" 0644 "$OWNER" <<'DESKTOP'
[Desktop Entry]
Type=Application
Name=vcreature exhibit
Comment=Starts the vcreature kiosk service
Exec=sh -c 'xset s off -dpms s noblank 2>/dev/null; systemctl --user import-environment DISPLAY XAUTHORITY WAYLAND_DISPLAY XDG_SESSION_TYPE; systemctl --user start vcreature-kiosk.service'
X-GNOME-Autostart-enabled=true
NoDisplay=true
DESKTOP

# 8. Autologin of the kiosk user (GDM or LightDM).
if [[ $AUTOLOGIN -eq 1 ]]; then
  if [[ -f /etc/gdm3/custom.conf ]]; then
    if [[ $DRY_RUN -eq 1 ]]; then
      "$REPO/packaging/gdm-autologin.sh" /etc/gdm3/custom.conf "$KIOSK_USER" --dry-run
    else
      "$REPO/packaging/gdm-autologin.sh" /etc/gdm3/custom.conf "$KIOSK_USER"
    fi
  elif [[ -d /etc/lightdm ]]; then
    put /etc/lightdm/lightdm.conf.d/50-vcreature-autologin.conf 0644 root:root <<LIGHTDM
[Seat:*]
autologin-user=$KIOSK_USER
autologin-user-timeout=0
LIGHTDM
  else
    say "no GDM or LightDM found: set up autologin of $KIOSK_USER in your display manager by hand"
  fi
else
  say "autologin left alone (--no-autologin)"
fi

if [[ -z "$PIN_HASH" ]] && ! grep -q '^pin_hash *= *"pbkdf2' "$SITE" 2>/dev/null; then
  say "no operator PIN yet: run '$APP/.venv/bin/vcreature kiosk-pin' and rerun with --pin-hash HASH"
fi
if [[ $DRY_RUN -eq 1 ]]; then
  say "dry run: nothing was changed"
else
  say "done; reboot, or log in as $KIOSK_USER, to start the exhibit"
fi
