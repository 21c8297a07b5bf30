# A Ray actor pool (pip install 'primer[ray]'). address: null starts a local cluster,
# "auto" joins a running one (ray start --head on the head node first).
backend: ray
workers: 2
address: null
