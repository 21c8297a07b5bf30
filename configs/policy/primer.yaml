# PRIMER's student: LSTM(64) over obstacle slots and over agent slots, 4 x 1024 ReLU, K x 22 tanh.
num_candidates: 6
lstm_hidden: 64
mlp_hidden: 1024
mlp_layers: 4
