#!/usr/bin/env bash
# Make a local CA, a TLS certificate for the aisd host, passwords for the controller and
# observer users, and the three Zenoh configurations that use them (deploy/security.md).
#
#   deploy/make-certs.sh [-o DIR] [-n HOSTNAME-OR-IP]... [-d DAYS]
#
# DIR (default ./ais-secrets) must not exist yet, or be empty. The server certificate names
# localhost and 127.0.0.1 and every -n given (the names clients connect to, e.g. -n robot1
# -n 192.168.1.20). Needs openssl. Writes into DIR:
#   ca.pem ca.key                      the CA (keep ca.key off the robot and the clients)
#   server.pem server.key passwords.txt aisd.json5    -> the aisd host
#   ca.pem controller.json5            -> the machine that runs aisc
#   ca.pem observer.json5              -> machines that only watch
set -euo pipefail

out="./ais-secrets"
days=825
names=()
while getopts "o:n:d:h" opt; do
  case "$opt" in
    o) out="$OPTARG" ;;
    n) names+=("$OPTARG") ;;
    d) days="$OPTARG" ;;
    h) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "make-certs.sh: usage: make-certs.sh [-o DIR] [-n HOSTNAME-OR-IP]... [-d DAYS]" >&2; exit 2 ;;
  esac
done
command -v openssl >/dev/null || { echo "make-certs.sh: error: openssl not found" >&2; exit 2; }
here="$(cd "$(dirname "$0")" && pwd)"
templates="$here/zenoh"
if [ -e "$out" ] && [ -n "$(ls -A "$out" 2>/dev/null)" ]; then
  echo "make-certs.sh: error: $out exists and is not empty (refusing to overwrite keys)" >&2
  exit 2
fi
mkdir -p "$out"
umask 077  # keys, passwords and client configurations: readable by their owner only

san="DNS:localhost,IP:127.0.0.1"
for n in "${names[@]}"; do
  if [[ "$n" =~ ^[0-9.]+$ || "$n" == *:* ]]; then san="$san,IP:$n"; else san="$san,DNS:$n"; fi
done

cd "$out"
# EC P-256 keys in PKCS#8 (what Zenoh's rustls reads).
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout ca.key -out ca.pem \
  -days "$days" -subj "/CN=ais-robotics local CA" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout server.key -out server.csr \
  -subj "/CN=${names[0]:-localhost}" 2>/dev/null
printf '%s\n' "basicConstraints=CA:FALSE" "keyUsage=critical,digitalSignature,keyEncipherment" \
  "extendedKeyUsage=serverAuth" "subjectAltName=$san" > server.ext
openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out server.pem \
  -days "$days" -extfile server.ext 2>/dev/null
rm -f server.csr server.ext ca.srl
chmod 644 ca.pem server.pem

password() { openssl rand -hex 16; }  # 128 bits, characters sed and JSON5 take as they are
ctl="$(password)"
obs="$(password)"
printf 'controller:%s\nobserver:%s\n' "$ctl" "$obs" > passwords.txt
cp "$templates/aisd.json5" aisd.json5
sed "s/@CONTROLLER_PASSWORD@/$ctl/" "$templates/controller.json5" > controller.json5
sed "s/@OBSERVER_PASSWORD@/$obs/" "$templates/observer.json5" > observer.json5

echo "make-certs.sh: wrote $(pwd): CA, server certificate for $san, users controller and observer"
echo "  aisd host:   server.pem server.key passwords.txt aisd.json5"
echo "               aisd serve --config aisd.json5 --listen tls/0.0.0.0:7447 ..."
echo "  controller:  ca.pem controller.json5"
echo "               aisc run idiotypic --connect tls/HOST:7447 --config controller.json5"
echo "  observers:   ca.pem observer.json5"
