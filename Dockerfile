# ROAR server image: Debian 12, built with the project's own install script.
# Stage 1 builds; stage 2 carries the programs and the shared libraries they
# link (found with ldd), plus PostgreSQL 15 for the embedded mode.
FROM debian:12 AS build
WORKDIR /src
COPY . .
RUN scripts/install-deps \
 && ROAR_BUILD_DIR=/build scripts/build roar-server roar-train-worker roar \
 && for b in /build/server/roar-server /build/server/roar-train-worker /build/client/roar; do \
      ldd "$b" | awk '/=> \//{print $3}'; done \
    | xargs -n1 readlink -f | xargs -n1 dpkg -S 2>/dev/null | cut -d: -f1 \
    | sort -u > /build/runtime-packages.txt

FROM debian:12
COPY --from=build /build/runtime-packages.txt /tmp/
RUN apt-get update \
 && apt-get install -y --no-install-recommends $(cat /tmp/runtime-packages.txt) \
      postgresql-15 postgresql-client-15 ca-certificates \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt
# roar-train-worker runs the training jobs; roar-server finds it next to itself.
COPY --from=build /build/server/roar-server /build/server/roar-train-worker /build/client/roar \
     /usr/local/bin/
EXPOSE 50051
ENTRYPOINT ["/usr/local/bin/roar-server", "--listen", "0.0.0.0:50051"]
