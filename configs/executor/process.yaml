# A local process pool; each worker builds its expert once.
backend: process
workers: 2
