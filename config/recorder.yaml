# ROS parameters of recorder_node (and `ros2 bag record`, which runs it in-process).
recorder_node:
  ros__parameters:
    output: ""                # bag directory (must not exist); empty = rosbag2_<YYYY_MM_DD-HH_MM_SS> here
    all_topics: true          # record every topic with a publisher, also ones that appear later
    topics: [""]              # topics to record when all_topics is false (also recorded if hidden)
    regex: ""                 # also record topics matching this regular expression
    exclude: ""               # never record topics matching this regular expression
    include_hidden: false     # record hidden topics (a name part starting with '_')
    discovery_period: 0.5     # [s] how often the graph is polled for new topics
    qos_depth: 200            # [messages] history depth of each recording subscription (~1 s at lockstep top speed)
    queue_size: 20000         # [messages] hand-over queue to the writer thread (full queue = counted drop)
    chunk_size: 1048576       # [bytes] MCAP chunk size (uncompressed) that triggers a chunk write
    flush_period: 1.0         # [s] a non-empty chunk older than this is written anyway (max loss on SIGKILL)
    compression: none         # MCAP chunk compression: none | zstd | lz4
    max_bag_size: 0           # [bytes] split to a new file beyond this size (0 = never)
    max_bag_duration: 0.0     # [s] split to a new file beyond this much recorded time (0 = never)
    fsync: true               # fsync after every chunk
    custom_data: [""]         # KEY=VALUE strings stored in metadata.yaml custom_data (e.g. controller=t_graph)
    mmap_threshold: 131072    # [bytes] buffers this big or bigger get their own mapping, freed to the OS (glibc; 0 = default)
    stats_period: 10.0        # [s] how often to log received / written / dropped counts (0 = never)
