# evb_protocol: what the server and its clients agree on besides the wire types: default URLs and
# channels, the reply-port rule, client ids, the authentication envelope, the checked decoder of
# every wire type, the typed message channel every endpoint receives and publishes through, the
# publish-only sender (LCM's datagrams, no group membership), the direct receiver of LCM's udpm datagrams (no
# LCM receive thread), the shard map and the table of the server's counters.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
evb_library(protocol SOURCES auth.cc channel.cc decoders.cc endpoints.cc lcm_datagrams.cc publisher.cc shards.cc
  udp_buffers.cc udpm_receiver.cc udpm_sender.cc
  DEPS evb::base evb::lcmtypes OpenSSL::Crypto)
