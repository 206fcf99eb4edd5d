# The trot image: the one `trot` binary and the C libraries it links, on no base image, so it
# builds where no registry can be reached. Build it with deploy/container/build.sh, which
# stages the binary (debug info stripped), the libraries `ldd` lists and an empty data folder
# into the build context this file expects.
FROM scratch
COPY rootfs/ /
# The data folder belongs to the image's user: the coordinator's store and bundles, and (by
# XDG_CACHE_HOME) a worker's bundle cache, since the image has no home or cache folder.
COPY --chown=10001:10001 data/ /data/
USER 10001:10001
ENV XDG_CACHE_HOME=/data/cache
WORKDIR /data
VOLUME ["/data"]
EXPOSE 50051
ENTRYPOINT ["/trot"]
CMD ["--help"]
