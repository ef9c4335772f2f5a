#!/usr/bin/env bash
# Drives one semmap session with curl, as a shell script on a robot would.
#
# usage: curl_session.sh SEQUENCE_DIR [SESSION_NAME]
#
# SEQUENCE_DIR is a recorded sequence in the TUM layout (rgb.txt, depth.txt, TUM3.yaml,
# truth_cam_poses.txt, masks/), e.g. one written by `semmap-data synth`. The server is
# $SEMMAP_SERVER (default http://127.0.0.1:8080), with $SEMMAP_TOKEN as bearer token if set.
#
# It creates the session, uploads the sequence's occupancy grid when it has one, posts every
# frame (colour, depth, instance mask and a meta part with the pose split into
# map -> base_footprint -> camera_optical_frame), then asks for the objects, the nearest oven
# and a goal pose next to it, and exports the map. Needs curl and python3 (to read JSON).
set -euo pipefail

root=${1:?usage: curl_session.sh SEQUENCE_DIR [SESSION_NAME]}
name=${2:-curl-example}
server=${SEMMAP_SERVER:-http://127.0.0.1:8080}
auth=()
[ -n "${SEMMAP_TOKEN:-}" ] && auth=(-H "Authorization: Bearer $SEMMAP_TOKEN")

# curl that fails on HTTP errors and prints the server's error message.
api() {
  local out status
  if ! out=$(curl -sS "${auth[@]}" -w '\n%{http_code}' "$@"); then
    echo "curl_session: curl $* failed" >&2
    exit 1
  fi
  status=${out##*$'\n'}
  out=${out%$'\n'*}
  if [ "$status" -lt 200 ] || [ "$status" -ge 300 ]; then
    echo "curl_session: HTTP $status: $out" >&2
    exit 1
  fi
  printf '%s' "$out"
}
field() { python3 -c 'import json,sys; d=json.load(sys.stdin); print(eval("d" + sys.argv[1]))' "$1"; }

spec=$(python3 -c 'import json,sys; print(json.dumps({"name": sys.argv[1]}))' "$name")
created=$(api -X POST -H 'Content-Type: application/json' -d "$spec" "$server/v1/sessions")
sid=$(echo "$created" | field '["id"]')
echo "session $sid"
base="$server/v1/sessions/$sid"

if [ -f "$root/grid.yaml" ]; then
  api -X PUT -F "yaml=@$root/grid.yaml" -F "image=@$root/grid.pgm" "$base/grid" >/dev/null
  echo "grid uploaded"
fi

# The camera intrinsics from TUM3.yaml, the instances from masks/masks.json.
yaml_value() { awk -F': *' -v k="$1" '$1 == k { print $2 }' "$root/TUM3.yaml"; }
intrinsics=$(printf '{"width": %s, "height": %s, "fx": %s, "fy": %s, "cx": %s, "cy": %s}' \
  "$(yaml_value Camera.width)" "$(yaml_value Camera.height)" "$(yaml_value Camera.fx)" \
  "$(yaml_value Camera.fy)" "$(yaml_value Camera.cx)" "$(yaml_value Camera.cy)")
depth_scale=$(yaml_value DepthMapFactor)
instances=$(python3 -c 'import json,sys; print(json.dumps([{"id": i["id"], "class": i["class"]}
  for i in json.load(open(sys.argv[1]))["instances"]]))' "$root/masks/masks.json")

# One pose line "stamp tx ty tz qx qy qz qw" as the two transforms: base_footprint on the floor
# below the camera, heading where its optical axis points; the camera above it.
transforms() {
  echo "$1" | awk '{
    tx = $2; ty = $3; tz = $4; x = $5; y = $6; z = $7; w = $8
    yaw = atan2(2 * (y * z - w * x), 2 * (x * z + w * y))
    s = sin(yaw / 2); c = cos(yaw / 2)
    # q_base_camera = q_yaw^-1 * q_camera, with q_yaw^-1 = (0, 0, -s, c)
    bx = c * x + s * y; by = c * y - s * x; bz = c * z - s * w; bw = c * w + s * z
    printf "[{\"parent\": \"map\", \"child\": \"base_footprint\", \"translation\": [%.9g, %.9g, 0], \"rotation\": [0, 0, %.9g, %.9g]}, ", tx, ty, s, c
    printf "{\"parent\": \"base_footprint\", \"child\": \"camera_optical_frame\", \"translation\": [0, 0, %.9g], \"rotation\": [%.9g, %.9g, %.9g, %.9g]}]", tz, bx, by, bz, bw
  }'
}

mapfile -t colours < <(grep -v '^#' "$root/rgb.txt" | awk 'NF { print $2 }')
mapfile -t depths < <(grep -v '^#' "$root/depth.txt" | awk 'NF { print $2 }')
mapfile -t poses < <(grep -v '^#' "$root/truth_cam_poses.txt" | awk 'NF')
meta=$(mktemp)
trap 'rm -f "$meta"' EXIT
for i in "${!colours[@]}"; do
  [ "$i" -lt "${#poses[@]}" ] || break
  stamp=$(awk -v i="$i" 'BEGIN { printf "%.9g", i / 30 }')
  printf '{"stamp": %s, "intrinsics": %s, "depth_scale": %s, "transforms": %s, "instances": %s}' \
    "$stamp" "$intrinsics" "$depth_scale" "$(transforms "${poses[$i]}")" "$instances" >"$meta"
  answer=$(api -F "meta=<$meta;type=application/json" -F "color=@$root/${colours[$i]}" \
    -F "depth=@$root/${depths[$i]}" -F "masks=@$root/masks/$(printf '%04d' "$i")_mask.png" \
    "$base/frames")
  echo "frame $(echo "$answer" | field '["sequence"]'): $(echo "$answer" | field '["objects"]') objects"
done

api "$base/objects" | python3 -c 'import json,sys
for o in json.load(sys.stdin)["objects"]:
    print("object", o["id"], o["class"], "at", ",".join("%.2f" % v for v in o["centroid"]))'
nearest=$(api "$base/nearest?class=oven&from=0,0,0")
echo "nearest oven: object $(echo "$nearest" | field '["object"]["id"]'), $(echo "$nearest" | field '["distance_m"]') m"
goal=$(api "$base/goal?class=oven")
echo "goal: $(echo "$goal" | field '["goal"]["position"]') yaw $(echo "$goal" | field '["goal"]["yaw"]')"
curl -sS -f "${auth[@]}" -o "$meta" "$base/map?format=ot"
echo "map: $(wc -c <"$meta") bytes (.ot)"
