# ROS parameters of foxglove_bridge (the Foxglove WebSocket server of the live graph, on 127.0.0.1 only).
foxglove_bridge:
  ros__parameters:
    port: 8765                # TCP port on 127.0.0.1 (0 = any free port; the log line "ready" names it)
    discovery_period: 0.5     # [s] how often the graph is polled for new topics (advertised as channels)
    include_hidden: false     # also bridge hidden topics (a name part starting with '_')
    qos_depth: 200            # [messages] history depth of each ROS subscription (~0.5 s at lockstep top speed)
    message_backlog: 1024     # [messages] per-client send queue of foxglove-sdk; the oldest message is dropped when full
