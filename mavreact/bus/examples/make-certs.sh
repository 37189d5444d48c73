#!/bin/sh
# Make a private certificate authority and the certificates of the secure example:
#   ca.pem / ca-key.pem          the fleet's CA (keep ca-key.pem offline)
#   router.pem / router-key.pem  the router's server certificate (CN router, SAN below)
#   gcs.pem / gcs-key.pem        the ground station's client certificate (CN gcs)
#   vehicle-N.pem / -key.pem     one client certificate per vehicle (CN vehicle-N)
# Usage: sh make-certs.sh OUTDIR [ROUTER_SAN] [VEHICLES]
#   ROUTER_SAN defaults to "DNS:localhost,IP:127.0.0.1" (add the router's real name/address);
#   VEHICLES defaults to 2. Needs the openssl command-line tool.
set -eu
out=${1:?usage: make-certs.sh OUTDIR [ROUTER_SAN] [VEHICLES]}
san=${2:-DNS:localhost,IP:127.0.0.1}
vehicles=${3:-2}
mkdir -p "$out"
cd "$out"
days=825

openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days $days \
    -keyout ca-key.pem -out ca.pem -subj "/CN=mavreact fleet CA" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null

issue() {  # issue NAME EXTENSIONS...
    name=$1; shift
    openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout "$name-key.pem" \
        -out "$name.csr" -subj "/CN=$name" 2>/dev/null
    printf '%s\n' "$@" > "$name.ext"
    openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -days $days \
        -out "$name.pem" -extfile "$name.ext" 2>/dev/null
    rm -f "$name.csr" "$name.ext"
}

issue router "basicConstraints=CA:FALSE" "keyUsage=critical,digitalSignature" \
    "extendedKeyUsage=serverAuth,clientAuth" "subjectAltName=$san"
issue gcs "basicConstraints=CA:FALSE" "keyUsage=critical,digitalSignature" "extendedKeyUsage=clientAuth"
i=1
while [ "$i" -le "$vehicles" ]; do
    issue "vehicle-$i" "basicConstraints=CA:FALSE" "keyUsage=critical,digitalSignature" "extendedKeyUsage=clientAuth"
    i=$((i + 1))
done
rm -f ca.srl
chmod 600 ./*-key.pem
echo "certificates written to $(pwd)"
