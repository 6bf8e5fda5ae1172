#!/usr/bin/env bash
# Turn on GDM's automatic login of one user in a custom.conf (the installer's step 8).
#
#   packaging/gdm-autologin.sh FILE USER [--dry-run]
#
# Sets AutomaticLoginEnable=true and AutomaticLogin=USER in the [daemon] section, uncommenting
# the lines Ubuntu ships commented out, adding the section or the keys where they are missing,
# and leaving every other line alone.  Prints what it changed; a second run changes nothing.
set -euo pipefail

FILE="${1:?usage: gdm-autologin.sh FILE USER [--dry-run]}"
USER_NAME="${2:?usage: gdm-autologin.sh FILE USER [--dry-run]}"
DRY_RUN=0
[[ "${3:-}" == "--dry-run" ]] && DRY_RUN=1
[[ -f "$FILE" ]] || { echo "gdm-autologin: $FILE: no such file" >&2; exit 2; }
[[ "$USER_NAME" =~ ^[a-z_][a-z0-9_-]*$ ]] || { echo "gdm-autologin: bad user name $USER_NAME" >&2; exit 2; }

# The new file: keys set inside [daemon] (a commented default counts as the key's place).
new="$(awk -v user="$USER_NAME" '
  function flush() {
    if (in_daemon) {
      if (!seen["AutomaticLoginEnable"]) print "AutomaticLoginEnable=true"
      if (!seen["AutomaticLogin"]) print "AutomaticLogin=" user
    }
  }
  /^\[/ { flush(); in_daemon = ($0 ~ /^\[daemon\][[:space:]]*$/); if (in_daemon) had_daemon = 1; print; next }
  in_daemon && /^#?[[:space:]]*AutomaticLoginEnable[[:space:]]*=/ {
    if (!seen["AutomaticLoginEnable"]++) print "AutomaticLoginEnable=true"; next }
  in_daemon && /^#?[[:space:]]*AutomaticLogin[[:space:]]*=/ {
    if (!seen["AutomaticLogin"]++) print "AutomaticLogin=" user; next }
  { print }
  END { flush(); if (!had_daemon) { print "[daemon]"; print "AutomaticLoginEnable=true"; print "AutomaticLogin=" user } }
' "$FILE")"

if [[ "$new" == "$(cat "$FILE")" ]]; then
  echo "gdm-autologin: $FILE already logs in $USER_NAME"
elif [[ $DRY_RUN -eq 1 ]]; then
  echo "+ edit $FILE:"; diff <(cat "$FILE") <(printf '%s\n' "$new") | sed 's/^/    | /' || true
else
  printf '%s\n' "$new" >"$FILE.vcreature-new"
  chmod --reference="$FILE" "$FILE.vcreature-new" 2>/dev/null || true
  mv "$FILE.vcreature-new" "$FILE"
  echo "gdm-autologin: $FILE now logs in $USER_NAME automatically"
fi
