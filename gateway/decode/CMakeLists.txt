# gateway/decode/: candump logs decoded into frames, CSV, JSON and bus statistics.
inclino_library(inclino_gateway_decode inclino_protocol fmt::fmt)
