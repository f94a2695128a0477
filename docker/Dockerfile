# Otolith on Debian 12: the same install script and build as a developer machine, `otolith serve`
# as the entrypoint. Build from the repository root:
#   docker build -f docker/Dockerfile -t otolith .
FROM debian:12
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh
COPY . /src
RUN /src/scripts/build.sh -DOTOLITH_BUILD_TESTS=OFF -DOTOLITH_BUILD_BENCHMARKS=OFF \
 && cmake --install /src/build --prefix /usr/local
EXPOSE 8080
ENTRYPOINT ["/usr/local/bin/otolith", "serve"]
CMD ["--config", "/usr/local/etc/otolith/otolith.yaml"]
