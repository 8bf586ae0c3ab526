# evb_protocol: what the server and its clients agree on besides the wire types: default URLs and
# channels, the reply-port rule, client ids, and decoders for untrusted bytes.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
evb_library(protocol SOURCES auth.cc endpoints.cc shards.cc wire_decode.cc DEPS evb::base evb::lcmtypes OpenSSL::Crypto)
